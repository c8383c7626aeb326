"""The reward of SPEC eq. 3–4."""

from __future__ import annotations

import numpy as np

from asv_agent.lake.scenario import RewardConfig


def step_reward(config: RewardConfig, legal: np.ndarray, r_target: np.ndarray) -> np.ndarray:
    """Reward of a move, from R of its target cell taken before the step's update.

    The SPEC's `(r_max − r_min)/255 · (R(q) − R(p)) + r_min` has R(p) = 0, because the agent's
    own cell p was visited last step (W(p) = 0). An illegal move earns `c_illegal`.
    """
    scale = (config.r_max - config.r_min) / 255.0
    return np.where(legal, scale * r_target + config.r_min, config.c_illegal)
