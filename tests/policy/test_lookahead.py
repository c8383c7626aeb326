"""lookahead: its trees, its predictions against the simulator, its ranking and determinism."""

import itertools

import numpy as np
import pytest

from asv_agent.evaluation.runner import evaluate_policy
from asv_agent.patrol.actions import Action, transition_tables
from asv_agent.patrol.batch import BatchedPatrol, start_cells
from asv_agent.patrol.metrics import importance_weights
from asv_agent.policy.base import ILLEGAL_SCORE, Policy
from asv_agent.policy.lookahead import LookaheadPolicy, build_tree
from asv_agent.policy.paths import distance_matrix
from tests.conftest import make_scenario


def walked_batch(scenario, n_steps, seed=0, n_episodes=1):
    """A batch after `n_steps` random legal moves from paired start cells."""
    rng = np.random.default_rng(seed)
    batch = BatchedPatrol(scenario, n_episodes, state_format="position")
    batch.reset(start_cells(scenario, seed, n_episodes))
    for _ in range(n_steps):
        legal = batch.legal_actions()
        batch.step([rng.choice(np.flatnonzero(row)) for row in legal])
    return batch


def action_to(next_cell, source, target):
    """The action that moves from `source` to the neighbouring `target`."""
    return int(np.flatnonzero(next_cell[source] == target)[0])


def leaf_paths(tree):
    return [tuple(p) for p in tree.path_cells(np.arange(tree.n_leaves))]


@pytest.mark.parametrize("prune", [False, True])
def test_tree_holds_every_legal_sequence_once(irregular_scenario, prune):
    next_cell, legal = transition_tables(irregular_scenario.grid.visitable)
    start, depth = int(start_cells(irregular_scenario, 0, 1)[0]), 3
    expected = []
    for actions in itertools.product(range(8), repeat=depth):
        cells, ok = [start], True
        for a in actions:
            ok &= bool(legal[cells[-1], a])
            cells.append(int(next_cell[cells[-1], a]))
        back = any(cells[j] == cells[j - 2] for j in range(2, len(cells)))
        if ok and not (prune and back):
            expected.append(tuple(cells[1:]))
    tree = build_tree(start, depth, next_cell, legal, prune_backtracks=prune)
    assert sorted(leaf_paths(tree)) == sorted(expected)
    # Leaves come grouped by first move, in action order.
    firsts = [int(np.flatnonzero(next_cell[start] == p[0])[0]) for p in leaf_paths(tree)]
    assert firsts == sorted(firsts)


def test_a_dead_end_keeps_its_way_back():
    scenario = make_scenario(np.ones((1, 3)))  # a corridor: from an end, only back is legal
    next_cell, legal = transition_tables(scenario.grid.visitable)
    tree = build_tree(1, 3, next_cell, legal, prune_backtracks=True)
    assert sorted(leaf_paths(tree)) == [(0, 1, 2), (2, 1, 0)]


@pytest.mark.parametrize("idleness_weight", [0.0, 0.01])
def test_sequence_returns_equal_the_simulators_discounted_rewards(
    irregular_scenario, idleness_weight
):
    scenario, discount, depth = irregular_scenario, 0.9, 3
    batch = walked_batch(scenario, 25, seed=4)
    policy = LookaheadPolicy(
        depth, discount, idleness_weight=idleness_weight, prune_backtracks=False
    )
    policy.reset(scenario, batch.trajectory[:, 0], seed=0)
    tree = policy.tree(int(batch.cells[0]))
    predicted = policy.sequence_returns(batch.history, 0, tree)

    # Replay the same history in one episode per sequence, then play each sequence out.
    n, episodes = tree.n_leaves, np.arange(tree.n_leaves)
    replay = BatchedPatrol(scenario, n, state_format="position")
    replay.reset(np.repeat(batch.trajectory[0, 0], n))
    for source, target in itertools.pairwise(batch.trajectory[0, : batch.step_count + 1]):
        replay.step(np.repeat(action_to(replay.next_cell, source, target), n))
    w = importance_weights(scenario)
    last_visit = np.maximum(replay.history.last_visit_step, 0)  # idleness counts from t = 0
    paths = np.column_stack([np.full(n, tree.start), tree.path_cells(episodes)])
    simulated = np.zeros(n)
    for level in range(depth):
        targets = paths[:, level + 1]
        actions = [action_to(replay.next_cell, a, b) for a, b in paths[:, level : level + 2]]
        idle = replay.step_count - last_visit[episodes, targets]
        _, rewards, legal = replay.step(actions)
        assert legal.all()
        simulated += discount**level * (rewards + idleness_weight * w[targets] * idle)
        last_visit[episodes, targets] = replay.step_count
    np.testing.assert_allclose(predicted, simulated, rtol=0, atol=1e-9)


def test_depth_one_scores_are_the_rewards_of_each_move(irregular_scenario):
    batch = walked_batch(irregular_scenario, 12, seed=2)
    policy = LookaheadPolicy(depth=1, leaf_weight=0.0, idleness_weight=0.0)
    policy.reset(irregular_scenario, batch.trajectory[:, 0], seed=0)
    decision = policy.rank(batch.history, batch.legal_actions())
    for action in np.flatnonzero(batch.legal_actions()[0]):
        trial = walked_batch(irregular_scenario, 12, seed=2)  # the same history again
        _, reward, _ = trial.step([action])
        assert decision.scores[0, action] == pytest.approx(reward[0], abs=1e-12)
    assert (decision.scores[0, ~batch.legal_actions()[0]] == ILLEGAL_SCORE).all()


def test_leaf_value_is_the_best_discounted_gain_off_the_sequence(irregular_scenario):
    scenario, depth, discount, idleness_weight = irregular_scenario, 3, 0.9, 0.01
    batch = walked_batch(scenario, 30, seed=6)
    policy = LookaheadPolicy(depth, discount, idleness_weight=idleness_weight)
    policy.reset(scenario, batch.trajectory[:, 0], seed=0)
    tree = policy.tree(int(batch.cells[0]))
    leaf = policy.leaf_values(batch.history, 0, tree)

    h, reward = batch.history, scenario.reward
    distances, w = distance_matrix(scenario.grid.visitable), importance_weights(scenario)
    visitable = np.flatnonzero(scenario.grid.visitable.ravel())
    for k, path in enumerate(leaf_paths(tree)):
        best = 0.0
        for cell in set(visitable) - set(path):
            d = distances[path[-1], cell]
            arrival = h.step + depth + d - 1
            age = arrival - h.last_visit_step[0, cell]
            r = min(age * scenario.params.w_recovery_per_step, 1.0) * h.r_abs[0, cell]
            gain = (reward.r_max - reward.r_min) / 255 * r + idleness_weight * w[cell] * min(
                age, arrival
            )
            best = max(best, discount ** (d - 1) * gain)
        assert leaf[k] == pytest.approx(best, abs=1e-9)


def test_the_one_unvisited_neighbour_ranks_first():
    # A 3 × 3 lake; every cell but the north-west corner visited, the agent back in the centre.
    scenario = make_scenario(np.ones((3, 3)), episode_steps=20)
    batch = BatchedPatrol(scenario, 1, state_format="position")
    batch.reset(np.array([4]))
    for action in (Action.N, Action.E, Action.S, Action.S, Action.W, Action.W, Action.N):
        batch.step([action])
    batch.step([Action.E])  # back to the centre
    for depth in (1, 2, 4):
        policy = LookaheadPolicy(depth=depth)
        policy.reset(scenario, np.array([4]), seed=0)
        assert policy.rank(batch.history, batch.legal_actions()).ranking[0, 0] == Action.NW


def test_rankings_are_complete_with_illegal_moves_last(irregular_scenario):
    policy = LookaheadPolicy(depth=3)
    assert isinstance(policy, Policy)
    batch = BatchedPatrol(irregular_scenario, 4, state_format="position")
    starts = start_cells(irregular_scenario, 0, 4)
    batch.reset(starts)
    policy.reset(irregular_scenario, starts, seed=0)
    for _ in range(30):
        legal = batch.legal_actions()
        decision = policy.rank(batch.history, legal)
        for ranking, mask, scores in zip(decision.ranking, legal, decision.scores, strict=True):
            n_legal = int(mask.sum())
            assert sorted(ranking.tolist()) == list(range(8))
            assert mask[ranking[:n_legal]].all() and not mask[ranking[n_legal:]].any()
            assert np.all(np.diff(scores[ranking[:n_legal]]) <= 0)
        batch.step(decision.ranking[:, 0])


def test_same_seed_gives_same_episodes_and_ties_depend_on_it():
    scenario = make_scenario(np.ones((6, 6)), episode_steps=40)  # homogeneous: many ties
    first = evaluate_policy(scenario, LookaheadPolicy(depth=2), 3, seed=5)
    again = evaluate_policy(scenario, LookaheadPolicy(depth=2), 3, seed=5)
    other = evaluate_policy(scenario, LookaheadPolicy(depth=2), 3, seed=6)
    assert np.array_equal(first.trajectories, again.trajectories)
    assert not np.array_equal(first.trajectories[:, 1:], other.trajectories[:, 1:])


def test_plans_from_wherever_the_agent_ends_up(irregular_scenario):
    # After the daemon falls back to another action, the plan is that of a fresh policy.
    batch = walked_batch(irregular_scenario, 10, seed=3)
    policy = LookaheadPolicy(depth=3)
    policy.reset(irregular_scenario, batch.trajectory[:, 0], seed=0)
    decision = policy.rank(batch.history, batch.legal_actions())
    batch.step(decision.ranking[:, -1 - int((~batch.legal_actions()[0]).sum())])  # worst legal
    fresh = LookaheadPolicy(depth=3)
    fresh.reset(irregular_scenario, batch.trajectory[:, 0], seed=0)
    np.testing.assert_array_equal(
        policy.rank(batch.history, batch.legal_actions()).scores,
        fresh.rank(batch.history, batch.legal_actions()).scores,
    )


def test_covers_the_whole_irregular_lake(irregular_scenario):
    result = evaluate_policy(irregular_scenario, LookaheadPolicy(depth=3), 4, seed=0)
    assert (result.metrics.coverage == 1.0).all()


def test_rejects_bad_parameters():
    with pytest.raises(ValueError, match="depth"):
        LookaheadPolicy(depth=0)
    with pytest.raises(ValueError, match="discount"):
        LookaheadPolicy(discount=1.5)
    with pytest.raises(ValueError, match="non-negative"):
        LookaheadPolicy(leaf_weight=-1.0)
