"""The SPEC's metrics, computed by hand on a 2 × 3 grid (see the numbers in each test)."""

import numpy as np
import pytest

from asv_agent.patrol.actions import Action
from asv_agent.patrol.batch import BatchedPatrol
from asv_agent.patrol.metrics import episode_metrics
from tests.conftest import make_scenario

# Start (0,0); E → (0,1); E → (0,2); E is off the grid: stay on (0,2); SW → (1,1).
# (1,0) is never visited; (0,0) is visited only at t = 0, so it has no gap.
ACTIONS = [Action.E, Action.E, Action.E, Action.SW]
TRAJECTORY = [(0, 0), (0, 1), (0, 2), (0, 2), (1, 1)]


def run(scenario):
    batch = BatchedPatrol(scenario, n_episodes=1)
    batch.reset(np.array([0]))
    rewards, legal = [], []
    for action in ACTIONS:
        _, reward, ok = batch.step(np.array([action]))
        rewards.append(float(reward[0]))
        legal.append(bool(ok[0]))
    return batch, rewards, legal


def test_trajectory_includes_start_and_stays_after_illegal_move(tiny_grid):
    batch, _, legal = run(make_scenario(tiny_grid, episode_steps=4))
    cells = [divmod(int(c), 3) for c in batch.trajectory[0]]
    assert cells == TRAJECTORY
    assert legal == [True, True, False, True]


def test_homogeneous_metrics_match_hand_computation(tiny_grid):
    scenario = make_scenario(tiny_grid, episode_steps=4)
    batch, rewards, _ = run(scenario)
    m = episode_metrics(scenario, batch.trajectory, batch.episode_reward)
    # Visited 4 of 5 cells. μ: (0,1) = 1, (0,2) = (2 + 1)/2, (1,1) = 4.
    assert m.coverage[0] == pytest.approx(0.8)
    t_mean = (1 + 1.5 + 4) / 3
    h_mean = np.sqrt(((1 - t_mean) ** 2 + (1.5 - t_mean) ** 2 + (4 - t_mean) ** 2) / 3)
    assert m.t_mean[0] == pytest.approx(t_mean)
    assert m.t_eff[0] == pytest.approx(t_mean / 0.8)
    assert m.h_eff[0] == pytest.approx(h_mean / 0.8)
    # Idleness summed over the 5 cells at t = 1…4: 4, 7, 11, 12.
    assert m.avg_idleness[0] == pytest.approx((4 + 7 + 11 + 12) / (4 * 5))
    assert m.worst_idleness[0] == 4
    # Three new cells at R = 255 give r_max; the illegal move gives C_illegal.
    assert rewards == pytest.approx([5.0, 5.0, -10.0, 5.0])
    assert m.reward[0] == pytest.approx(5.0)
    assert m.visit_counts[0].reshape(2, 3).tolist() == [[1, 1, 2], [0, 1, 0]]


def test_nonhomogeneous_metrics_use_importance_weights(tiny_grid):
    importance = [[255, 102, 51], [204, 153, 0]]
    scenario = make_scenario(tiny_grid, importance, episode_steps=4)
    batch, rewards, _ = run(scenario)
    m = episode_metrics(scenario, batch.trajectory, batch.episode_reward)
    w = {"01": 0.4, "02": 0.2, "11": 0.6}
    assert m.coverage[0] == pytest.approx((255 + 102 + 51 + 153) / (255 + 102 + 51 + 204 + 153))
    t_mean = (1 * w["01"] + 1.5 * w["02"] + 4 * w["11"]) / 3
    h_mean = np.sqrt(
        ((1 - t_mean * w["01"]) ** 2 + (1.5 - t_mean * w["02"]) ** 2 + (4 - t_mean * w["11"]) ** 2)
        / 3
    )
    assert m.t_mean[0] == pytest.approx(t_mean)
    assert m.h_mean[0] == pytest.approx(h_mean)
    # Weighted idleness at t = 1…4: 2.6, 5.2, 8.0, 8.6.
    assert m.avg_idleness[0] == pytest.approx((2.6 + 5.2 + 8.0 + 8.6) / 20)
    assert m.worst_idleness[0] == 4
    # R(q) = 102, 51, illegal, 153: r = 5.5/255 · R − 0.5.
    assert rewards == pytest.approx([1.7, 0.6, -10.0, 2.8])


def test_cell_with_zero_importance_is_ignored_by_worst_idleness():
    scenario = make_scenario([[1, 1, 1]], [[255, 255, 0]], episode_steps=3)
    # Shuttle between the two important cells; the third (w = 0) is never visited.
    metrics = episode_metrics(scenario, np.array([[0, 1, 0, 1]]))
    assert metrics.worst_idleness[0] == 1
    assert metrics.coverage[0] == pytest.approx(1.0)
