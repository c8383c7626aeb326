"""`ASVPatrol-v0`: the Gymnasium environment of the patrolling model.

A thin view of `BatchedPatrol` with one episode, so that the environment and the batched
simulator step through the same code. Requires the `research` extra (gymnasium).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from asv_agent.lake.scenario import Scenario
from asv_agent.patrol.actions import N_ACTIONS
from asv_agent.patrol.batch import BatchedPatrol
from asv_agent.patrol.metrics import episode_metrics

ENV_ID = "ASVPatrol-v0"


class ASVPatrolEnv(gym.Env):
    """One ASV patrolling a lake grid.

    - Observation: uint8; RGB-2 (default) or RGB-1 images of shape (H, W, 3), or the position
      (row, col) of shape (2,).
    - Action: Discrete(8), in the SPEC's order N, S, E, W, NE, NW, SE, SW.
    - Reward: eq. 4 with the scenario's reward configuration.
    - Episodes never terminate; they are truncated after `scenario.episode_steps` steps.
    - `info["action_mask"]` (int8, shape (8,)) marks the legal moves from the current cell, and
      `info["metrics"]` holds the SPEC's metrics on the truncating step.
    - `reset(options={"start_cell": (row, col)})` picks the start; otherwise it is drawn from
      the visitable cells with the seeded generator.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: Scenario | None = None,
        state_format: str = "rgb2",
        render_mode: str | None = None,
    ) -> None:
        if scenario is None:
            from asv_agent.lake.catalog import load_scenario

            scenario = load_scenario("ypacarai-nonhomogeneous")
        self.scenario = scenario
        self.render_mode = render_mode
        self._batch = BatchedPatrol(scenario, n_episodes=1, state_format=state_format)
        self._visitable_cells = np.flatnonzero(scenario.grid.visitable.ravel())
        self._action_masks = self._batch.legal.astype(np.int8)  # per cell, copied out per step
        n_rows, n_cols = scenario.grid.shape
        if state_format == "position":
            self.observation_space = spaces.Box(
                0, max(n_rows, n_cols) - 1, shape=(2,), dtype=np.uint8
            )
        else:
            self.observation_space = spaces.Box(0, 255, shape=(n_rows, n_cols, 3), dtype=np.uint8)
        self.action_space = spaces.Discrete(N_ACTIONS)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        n_cols = self.scenario.grid.shape[1]
        if options and "start_cell" in options:
            row, col = options["start_cell"]
            start = row * n_cols + col
        else:
            start = self._visitable_cells[self.np_random.integers(self._visitable_cells.size)]
        states = self._batch.reset(np.array([start]))
        return states[0], self._info()

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        states, rewards, legal = self._batch.step(np.array([action]))
        info = self._info()
        info["legal"] = bool(legal[0])
        truncated = self._batch.truncated
        if truncated:
            metrics = episode_metrics(
                self.scenario, self._batch.trajectory, self._batch.episode_reward
            )
            info["metrics"] = {
                name: float(value[0])
                for name, value in vars(metrics).items()
                if name != "visit_counts"
            }
        return states[0], float(rewards[0]), False, truncated, info

    def _info(self) -> dict[str, Any]:
        cell = int(self._batch.cells[0])
        return {
            "action_mask": self._action_masks[cell].copy(),
            "cell": divmod(cell, self.scenario.grid.shape[1]),
            "step": self._batch.step_count,
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from asv_agent.patrol.render import render_rgb2

        image = render_rgb2(self._batch.history)[0]
        return np.kron(image, np.ones((16, 16, 1), dtype=np.uint8))


def register_env() -> None:
    """Register `ASVPatrol-v0` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="asv_agent.patrol.env:ASVPatrolEnv")
