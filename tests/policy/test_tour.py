"""tour: a closed legal cycle over every cell, as short as 2-opt and Or-opt make it."""

import itertools

import numpy as np
import pytest

from asv_agent.evaluation.runner import evaluate_policy
from asv_agent.patrol.actions import transition_tables
from asv_agent.patrol.batch import BatchedPatrol, start_cells
from asv_agent.policy.base import Policy
from asv_agent.policy.paths import distance_matrix
from asv_agent.policy.tour import (
    TourPolicy,
    _tour_for,
    improve,
    shortest_tour_order,
    tour_cycle,
    tour_length,
    two_opt,
)
from tests.conftest import make_scenario


def dumbbell():
    """Two 3 × 3 ponds joined by a one-cell-wide channel of three cells."""
    visitable = np.zeros((3, 9), dtype=bool)
    visitable[:, :3] = visitable[:, 6:] = True
    visitable[1, 3:6] = True
    return make_scenario(visitable, name="dumbbell")


def assert_closed_legal_cycle_over_every_cell(scenario, cycle):
    next_cell, legal = transition_tables(scenario.grid.visitable)
    for a, b in itertools.pairwise([*cycle, cycle[0]]):
        assert b in next_cell[a][legal[a]], f"{a} → {b} is not a legal move"
    visitable = set(np.flatnonzero(scenario.grid.visitable.ravel()).tolist())
    assert set(cycle) == visitable
    assert len(cycle) >= len(visitable)


@pytest.mark.parametrize("name", ["irregular", "dumbbell", "corridor", "open"])
def test_tour_is_a_closed_legal_cycle_over_every_cell(name, irregular_scenario):
    scenario = {
        "irregular": irregular_scenario,
        "dumbbell": dumbbell(),
        "corridor": make_scenario(np.ones((1, 5))),
        "open": make_scenario(np.ones((4, 5))),
    }[name]
    assert_closed_legal_cycle_over_every_cell(scenario, tour_cycle(scenario))


def test_tour_is_as_short_as_these_lakes_allow():
    # An open 4 × 5 lake has a Hamiltonian cycle; a corridor is walked there and back; the
    # dumbbell's channel is crossed twice, while each pond is swept once, in by one corner
    # next to the channel and out by the other.
    assert len(tour_cycle(make_scenario(np.ones((4, 5))))) == 20
    assert len(tour_cycle(make_scenario(np.ones((1, 5))))) == 8
    assert len(tour_cycle(dumbbell())) == 9 + 9 + 2 * 3


def test_tour_is_deterministic(irregular_scenario):
    first = tour_cycle(irregular_scenario)
    _tour_for.cache_clear()
    assert tour_cycle(irregular_scenario) == first


def test_improve_reaches_a_2_opt_local_optimum_no_longer_than_its_start(irregular_scenario):
    visitable = irregular_scenario.grid.visitable
    cells = np.flatnonzero(visitable.ravel())
    distances = distance_matrix(visitable)[np.ix_(cells, cells)]
    order = np.random.default_rng(0).permutation(cells.size)
    better = improve(order, distances)
    assert sorted(better.tolist()) == list(range(cells.size))
    assert tour_length(better, distances) <= tour_length(order, distances)
    assert not two_opt(better, distances)[1]


def test_a_disconnected_lake_has_no_tour():
    visitable = np.array([[1, 1, 0, 1, 1]], dtype=bool)
    cells = np.flatnonzero(visitable.ravel())
    with pytest.raises(ValueError, match="not all connected"):
        shortest_tour_order(distance_matrix(visitable)[np.ix_(cells, cells)])


def test_policy_follows_the_cycle_from_each_start(irregular_scenario):
    policy = TourPolicy()
    assert isinstance(policy, Policy)
    cycle = tour_cycle(irregular_scenario)
    scenario = make_scenario(
        irregular_scenario.grid.visitable,
        irregular_scenario.importance,
        episode_steps=2 * len(cycle),
    )
    result = evaluate_policy(scenario, policy, 3, seed=0)
    assert policy.cycle_cells() == cycle and policy.cycle_length == len(cycle)
    doubled = [*cycle, *cycle]
    for trajectory in result.trajectories.tolist():
        entry = doubled.index(trajectory[0])
        assert trajectory[: len(cycle) + 1] == doubled[entry : entry + len(cycle) + 1]
    assert (result.metrics.coverage == 1.0).all()
    assert (result.metrics.worst_idleness <= len(cycle)).all()


def test_ranking_puts_the_move_to_the_next_cycle_cell_first_and_illegal_last(irregular_scenario):
    policy = TourPolicy()
    batch = BatchedPatrol(irregular_scenario, 1, state_format="position")
    starts = start_cells(irregular_scenario, 1, 1)
    batch.reset(starts)
    policy.reset(irregular_scenario, starts, seed=0)
    cycle = policy.cycle_cells()
    next_cell, _ = transition_tables(irregular_scenario.grid.visitable)
    legal = batch.legal_actions()
    ranking = policy.rank(batch.history, legal).ranking[0]
    position = cycle.index(int(starts[0]))
    assert next_cell[starts[0], ranking[0]] == cycle[(position + 1) % len(cycle)]
    n_legal = int(legal[0].sum())
    assert legal[0][ranking[:n_legal]].all() and not legal[0][ranking[n_legal:]].any()


def test_policy_rejoins_the_cycle_after_a_fallback_move(irregular_scenario):
    policy = TourPolicy()
    batch = BatchedPatrol(irregular_scenario, 1, state_format="position")
    starts = start_cells(irregular_scenario, 2, 1)
    batch.reset(starts)
    policy.reset(irregular_scenario, starts, seed=0)
    cycle = policy.cycle_cells()
    # The daemon takes the second-best action once, then follows the policy again.
    batch.step(policy.rank(batch.history, batch.legal_actions()).ranking[:, 1])
    for _ in range(2 * len(cycle)):
        batch.step(policy.rank(batch.history, batch.legal_actions()).ranking[:, 0])
    # Once back on the cycle, the agent goes round it in order.
    tail = batch.trajectory[0, : batch.step_count + 1][-len(cycle) - 1 :].tolist()
    position = cycle.index(tail[0])
    assert tail == [cycle[(position + k) % len(cycle)] for k in range(len(cycle) + 1)]
