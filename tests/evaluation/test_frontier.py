"""The trajectory search behind benchmarks/metric_frontier.py."""

import itertools

import numpy as np
import pytest

from asv_agent.evaluation.frontier import anneal
from asv_agent.evaluation.runner import evaluate_policy
from asv_agent.patrol.actions import transition_tables
from asv_agent.patrol.metrics import episode_metrics
from asv_agent.policy.factory import make_policy
from tests.conftest import SMALL_LAKE, make_scenario


@pytest.fixture
def lake():
    return make_scenario(SMALL_LAKE, name="small-lake", episode_steps=60)


def random_trajectories(lake, n):
    result = evaluate_policy(lake, make_policy("random", lake), 1, 3)
    return np.repeat(result.trajectories, n, axis=0), result.metrics


def test_annealing_improves_on_its_start_with_a_legal_trajectory(lake):
    initial, start_metrics = random_trajectories(lake, 4)
    t_bar, i_bar = float(start_metrics.t_eff[0]), float(start_metrics.avg_idleness[0])
    found = anneal(lake, initial, t_bar, i_bar, iterations=1500, seed=0)
    assert found.objective < 0.9  # the random walk itself scores exactly 1.0
    path = found.trajectory
    assert path[0] == initial[0, 0] and path.shape == initial[0].shape
    next_cell, _ = transition_tables(lake.grid.visitable)
    assert all(there in next_cell[here] for here, there in itertools.pairwise(path))
    # The reported figures are the metrics of the returned trajectory.
    metrics = episode_metrics(lake, path[None, :])
    assert found.t_eff == pytest.approx(metrics.t_eff[0])
    assert found.avg_idleness == pytest.approx(metrics.avg_idleness[0])
    assert found.objective == pytest.approx(max(found.t_eff / t_bar, found.avg_idleness / i_bar))


def test_the_search_is_reproducible_for_a_seed(lake):
    initial, m = random_trajectories(lake, 2)
    bars = float(m.t_eff[0]), float(m.avg_idleness[0])
    first = anneal(lake, initial, *bars, iterations=200, seed=4)
    second = anneal(lake, initial, *bars, iterations=200, seed=4)
    assert np.array_equal(first.trajectory, second.trajectory)


def test_chains_must_share_their_start_cell(lake):
    a = evaluate_policy(lake, make_policy("random", lake), 2, 0).trajectories
    if a[0, 0] == a[1, 0]:
        a[1, 0] = next(c for c in np.flatnonzero(lake.grid.visitable.ravel()) if c != a[0, 0])
    with pytest.raises(ValueError, match="same cell"):
        anneal(lake, a, 100.0, 50.0, iterations=1)
