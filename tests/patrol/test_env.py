"""The Gymnasium environment: spaces, seeding, check_env, and agreement with the batch."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from asv_agent.patrol.batch import BatchedPatrol
from asv_agent.patrol.env import ENV_ID, ASVPatrolEnv, register_env
from asv_agent.patrol.metrics import episode_metrics


@pytest.mark.parametrize("state_format", ["rgb2", "rgb1", "position"])
def test_check_env_passes(irregular_scenario, state_format):
    env = ASVPatrolEnv(irregular_scenario, state_format=state_format)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.uint8 and env.observation_space.contains(obs)
    assert info["action_mask"].shape == (8,)


def test_reset_with_seed_is_deterministic(irregular_scenario):
    env = ASVPatrolEnv(irregular_scenario)
    first, _ = env.reset(seed=42)
    env.reset(seed=1)
    again, _ = env.reset(seed=42)
    assert np.array_equal(first, again)


def test_action_mask_marks_exactly_the_legal_moves(irregular_scenario):
    env = ASVPatrolEnv(irregular_scenario, state_format="position")
    _, info = env.reset(seed=5)
    for action in range(8):
        env.reset(seed=5)
        _, reward, _, _, step_info = env.step(action)
        assert step_info["legal"] == bool(info["action_mask"][action])
        if not step_info["legal"]:
            assert reward == irregular_scenario.reward.c_illegal


def test_episode_is_truncated_not_terminated_with_metrics(irregular_scenario):
    env = ASVPatrolEnv(irregular_scenario)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(1, irregular_scenario.episode_steps + 1):
        _, _, terminated, truncated, info = env.step(int(rng.integers(8)))
        assert not terminated
        assert truncated == (step == irregular_scenario.episode_steps)
    assert set(info["metrics"]) >= {"coverage", "t_eff", "avg_idleness", "worst_idleness"}


def test_registered_id_makes_the_environment(irregular_scenario):
    register_env()
    env = gym.make(ENV_ID, scenario=irregular_scenario, disable_env_checker=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (*irregular_scenario.grid.shape, 3)


def test_env_and_batch_give_identical_states_rewards_and_metrics(irregular_scenario):
    scenario = irregular_scenario
    n_episodes = 3
    rng = np.random.default_rng(99)
    actions = rng.integers(0, 8, size=(scenario.episode_steps, n_episodes))
    envs = [ASVPatrolEnv(scenario) for _ in range(n_episodes)]
    starts = []
    env_states, env_rewards, env_metrics = [], [], []
    for k, env in enumerate(envs):
        obs, info = env.reset(seed=k)
        starts.append(info["cell"][0] * scenario.grid.shape[1] + info["cell"][1])
        states, rewards = [obs], []
        for t in range(scenario.episode_steps):
            obs, reward, _, _, info = env.step(int(actions[t, k]))
            states.append(obs)
            rewards.append(reward)
        env_states.append(states)
        env_rewards.append(rewards)
        env_metrics.append(info["metrics"])

    batch = BatchedPatrol(scenario, n_episodes)
    states = batch.reset(np.array(starts))
    for k in range(n_episodes):
        assert np.array_equal(states[k], env_states[k][0])
    for t in range(scenario.episode_steps):
        states, rewards, _ = batch.step(actions[t])
        for k in range(n_episodes):
            assert np.array_equal(states[k], env_states[k][t + 1])
            assert rewards[k] == env_rewards[k][t]
    metrics = episode_metrics(scenario, batch.trajectory, batch.episode_reward)
    for k in range(n_episodes):
        for name, value in env_metrics[k].items():
            np.testing.assert_equal(getattr(metrics, name)[k], value)
