"""The fast model agrees with the naive per-cell reading of the SPEC on seeded random episodes."""

import numpy as np
import pytest

from asv_agent.patrol.batch import BatchedPatrol, start_cells
from asv_agent.patrol.metrics import episode_metrics
from benchmarks.naive_model import NaivePatrol, naive_metrics

N_EPISODES = 4
N_STEPS = 120


@pytest.fixture
def episodes(irregular_scenario):
    scenario = irregular_scenario
    rng = np.random.default_rng(11)
    actions = rng.integers(0, 8, size=(N_STEPS, N_EPISODES))
    starts = start_cells(scenario, seed=3, n_episodes=N_EPISODES)
    return scenario, actions, starts


def test_states_and_rewards_match_naive_model(episodes):
    scenario, actions, starts = episodes
    n_cols = scenario.grid.shape[1]
    batch = BatchedPatrol(scenario, N_EPISODES)
    batch.reset(starts)
    naive = []
    for start in starts:
        model = NaivePatrol(scenario.grid.visitable, scenario.importance)
        model.reset(*divmod(int(start), n_cols))
        naive.append(model)
    for step_actions in actions:
        states, rewards, legal = batch.step(step_actions)
        for k, model in enumerate(naive):
            reward, ok = model.step(int(step_actions[k]))
            assert rewards[k] == pytest.approx(reward, abs=1e-9)
            assert legal[k] == ok
            assert states[k].tolist() == [[list(px) for px in row] for row in model.rgb2()]


def test_metrics_match_naive_model(episodes):
    scenario, actions, starts = episodes
    n_cols = scenario.grid.shape[1]
    batch = BatchedPatrol(scenario, N_EPISODES, state_format="position")
    batch.reset(starts)
    for step_actions in actions:
        batch.step(step_actions)
    metrics = episode_metrics(scenario, batch.trajectory[:, : N_STEPS + 1])
    for k in range(N_EPISODES):
        trajectory = [divmod(int(c), n_cols) for c in batch.trajectory[k, : N_STEPS + 1]]
        expected = naive_metrics(scenario.grid.visitable, scenario.importance, trajectory)
        for name, value in expected.items():
            assert getattr(metrics, name)[k] == pytest.approx(value), name
