"""random, greedy and lawnmower: ranking order, legality, determinism, full coverage."""

import numpy as np
import pytest

from asv_agent.evaluation.runner import evaluate_policy
from asv_agent.patrol.actions import Action
from asv_agent.patrol.batch import BatchedPatrol, start_cells
from asv_agent.policy.base import ILLEGAL_SCORE, Policy, rank_actions
from asv_agent.policy.lawnmower import LawnmowerPolicy, lawnmower_cycle
from asv_agent.policy.simple import GreedyPolicy, RandomPolicy
from tests.conftest import make_scenario

POLICIES = [RandomPolicy, GreedyPolicy, LawnmowerPolicy]


def test_rank_actions_orders_by_score_then_tiebreak_with_illegal_last():
    scores = np.array([[1.0, ILLEGAL_SCORE, 3.0, 3.0, 0.0, -1.0, ILLEGAL_SCORE, 2.0]])
    tiebreak = np.array([[0, 0, 0.1, 0.9, 0, 0, 0, 0]])
    assert rank_actions(scores, tiebreak)[0].tolist() == [3, 2, 7, 0, 4, 5, 1, 6]


@pytest.mark.parametrize("policy_type", POLICIES)
def test_every_policy_implements_the_interface_and_ranks_illegal_last(
    policy_type, irregular_scenario
):
    policy = policy_type()
    assert isinstance(policy, Policy)
    batch = BatchedPatrol(irregular_scenario, 5, state_format="position")
    starts = start_cells(irregular_scenario, 0, 5)
    batch.reset(starts)
    policy.reset(irregular_scenario, starts, seed=0)
    for _ in range(40):
        legal = batch.legal_actions()
        decision = policy.rank(batch.history, legal)
        assert decision.ranking.shape == (5, 8)
        for k in range(5):
            ranked = decision.ranking[k]
            assert sorted(ranked.tolist()) == list(range(8))
            n_legal = int(legal[k].sum())
            assert legal[k][ranked[:n_legal]].all() and not legal[k][ranked[n_legal:]].any()
        batch.step(decision.ranking[:, 0])


@pytest.mark.parametrize("policy_type", POLICIES)
def test_same_seed_gives_same_episodes(policy_type, irregular_scenario):
    first = evaluate_policy(irregular_scenario, policy_type(), 4, seed=3)
    second = evaluate_policy(irregular_scenario, policy_type(), 4, seed=3)
    assert np.array_equal(first.trajectories, second.trajectories)


def test_random_policy_differs_between_seeds_but_starts_are_paired(irregular_scenario):
    a = evaluate_policy(irregular_scenario, RandomPolicy(), 4, seed=1)
    b = evaluate_policy(irregular_scenario, GreedyPolicy(), 4, seed=1)
    c = evaluate_policy(irregular_scenario, RandomPolicy(), 4, seed=2)
    assert np.array_equal(a.trajectories[:, 0], b.trajectories[:, 0])
    assert not np.array_equal(a.trajectories, c.trajectories)


def test_greedy_picks_the_neighbour_with_highest_r():
    # A 3 × 3 lake: the agent in the centre, the north-east cell most important.
    importance = np.array([[51, 51, 255], [51, 51, 51], [102, 51, 51]])
    scenario = make_scenario(np.ones((3, 3)), importance, episode_steps=5)
    batch = BatchedPatrol(scenario, 1, state_format="position")
    batch.reset(np.array([4]))
    policy = GreedyPolicy()
    policy.reset(scenario, np.array([4]), seed=0)
    ranking = policy.rank(batch.history, batch.legal_actions()).ranking[0]
    assert ranking[0] == Action.NE and ranking[1] == Action.SW


def test_lawnmower_cycle_is_closed_legal_and_visits_every_cell(irregular_scenario):
    cycle = lawnmower_cycle(irregular_scenario)
    n_cols = irregular_scenario.grid.shape[1]
    assert set(cycle) == set(np.flatnonzero(irregular_scenario.grid.visitable.ravel()))
    for a, b in zip(cycle, [*cycle[1:], cycle[0]], strict=True):
        (ra, ca), (rb, cb) = divmod(a, n_cols), divmod(b, n_cols)
        assert max(abs(ra - rb), abs(ca - cb)) == 1


def test_lawnmower_episode_visits_every_cell_and_follows_the_cycle(irregular_scenario):
    steps = len(lawnmower_cycle(irregular_scenario))
    scenario = make_scenario(
        irregular_scenario.grid.visitable, irregular_scenario.importance, episode_steps=steps
    )
    result = evaluate_policy(scenario, LawnmowerPolicy(), 3, seed=0)
    assert (result.metrics.coverage == 1.0).all()
    assert (result.metrics.worst_idleness <= steps).all()


def test_lawnmower_resyncs_after_a_fallback_move(irregular_scenario):
    policy = LawnmowerPolicy()
    batch = BatchedPatrol(irregular_scenario, 1, state_format="position")
    starts = start_cells(irregular_scenario, 0, 1)
    batch.reset(starts)
    policy.reset(irregular_scenario, starts, seed=0)
    # The daemon takes the second-best action once, then follows the policy again.
    decision = policy.rank(batch.history, batch.legal_actions())
    batch.step(decision.ranking[:, 1])
    for _ in range(len(policy.cycle) * 2):
        batch.step(policy.rank(batch.history, batch.legal_actions()).ranking[:, 0])
    visited = set(batch.trajectory[0, : batch.step_count + 1].tolist())
    assert visited == set(policy.cycle)
