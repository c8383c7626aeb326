import numpy as np
import pytest

from asv_agent.training.replay import ReplayMemory

GAMMA = 0.9


def encoded_states(episode: int, step: int, n_envs: int) -> np.ndarray:
    """States whose first pixel says which (episode, step, env) rendered them."""
    states = np.zeros((n_envs, 2, 2, 3), dtype=np.uint8)
    states[:, 0, 0, 0] = episode
    states[:, 0, 0, 1] = step
    states[:, 0, 0, 2] = np.arange(n_envs)
    return states


def fill(memory: ReplayMemory, episodes: int, steps: int, n_envs: int) -> None:
    """Run `episodes` rounds; the reward of a step is 1000 · episode + step (per env + env/10)."""
    for episode in range(episodes):
        memory.start_episodes(encoded_states(episode, 0, n_envs))
        for step in range(steps):
            rewards = 1000.0 * episode + step + np.arange(n_envs) / 10
            legal = np.zeros((n_envs, 8), dtype=bool)
            legal[:, step % 8] = True
            memory.add(
                np.full(n_envs, step % 8), rewards, encoded_states(episode, step + 1, n_envs), legal
            )
        memory.end_episodes()


def all_transitions(memory: ReplayMemory):
    n = len(memory)
    return (
        memory.frames[memory.state_index[:n], 0, 0],
        memory.frames[memory.next_index[:n], 0, 0],
        memory.actions[:n],
        memory.returns[:n],
        memory.discounts[:n],
        memory.next_legal[:n],
    )


@pytest.mark.parametrize("n_step", [1, 3])
def test_n_step_transitions_sum_discounted_rewards_up_to_the_truncation(n_step):
    steps, n_envs = 5, 2
    memory = ReplayMemory(100, (2, 2, 3), n_envs, steps, GAMMA, n_step)
    fill(memory, episodes=1, steps=steps, n_envs=n_envs)
    assert len(memory) == steps * n_envs
    states, next_states, actions, returns, discounts, next_legal = all_transitions(memory)
    for s, s2, a, ret, disc, legal in zip(
        states, next_states, actions, returns, discounts, next_legal, strict=True
    ):
        step, env = int(s[1]), int(s[2])
        horizon = min(n_step, steps - step)  # shorter near the truncation, never past it
        assert s2[0] == s[0] and s2[2] == env
        assert s2[1] == step + horizon  # the state after `horizon` steps
        expected = sum(GAMMA**k * (step + k + env / 10) for k in range(horizon))
        assert ret == pytest.approx(expected, rel=1e-6)
        assert disc == pytest.approx(GAMMA**horizon)
        assert a == step % 8
        assert np.flatnonzero(legal).tolist() == [(step + horizon - 1) % 8]


def test_each_state_is_stored_once():
    steps, n_envs = 6, 3
    memory = ReplayMemory(1000, (2, 2, 3), n_envs, steps, GAMMA)
    fill(memory, episodes=2, steps=steps, n_envs=n_envs)
    assert memory.frame_cursor == 2 * (steps + 1) * n_envs  # states, not (s, s') pairs
    assert len(memory) == 2 * steps * n_envs


def test_a_full_ring_keeps_the_newest_transitions_with_intact_states():
    steps, n_envs, capacity = 7, 2, 20
    memory = ReplayMemory(capacity, (2, 2, 3), n_envs, steps, GAMMA, n_step=2)
    fill(memory, episodes=6, steps=steps, n_envs=n_envs)
    assert len(memory) == capacity
    states, next_states, _, returns, discounts, _ = all_transitions(memory)
    # Every transition still points at its own frames: its rewards encode its episode.
    reward_weight = (1.0 - discounts) / (1.0 - GAMMA)  # Σ_k γ^k over its horizon
    episode_of_return = np.floor(returns / (1000.0 * reward_weight) + 1e-6)
    assert (states[:, 0] == episode_of_return).all()
    assert (next_states[:, 0] == states[:, 0]).all()
    assert states[:, 0].min() >= 4  # only the last rounds remain


def test_sampling_is_reproducible_and_state_round_trips():
    memory = ReplayMemory(50, (2, 2, 3), 2, 5, GAMMA, n_step=2)
    fill(memory, episodes=3, steps=5, n_envs=2)
    copy = ReplayMemory(50, (2, 2, 3), 2, 5, GAMMA, n_step=2)
    copy.load_state_dict(memory.state_dict())
    first = memory.sample(np.random.default_rng(4), 16)
    second = copy.sample(np.random.default_rng(4), 16)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_saving_mid_episode_is_refused():
    memory = ReplayMemory(50, (2, 2, 3), 1, 5, GAMMA)
    memory.start_episodes(encoded_states(0, 0, 1))
    with pytest.raises(RuntimeError):
        memory.state_dict()
