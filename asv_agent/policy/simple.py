"""The simple baselines: random legal moves and one-step greedy on R."""

from __future__ import annotations

import numpy as np

from asv_agent.lake.scenario import Scenario
from asv_agent.patrol.actions import N_ACTIONS, transition_tables
from asv_agent.patrol.history import VisitHistory
from asv_agent.policy.base import Decision, decide


class RandomPolicy:
    """A uniform choice among the legal moves."""

    name = "random"

    def reset(self, scenario: Scenario, start_cells: np.ndarray, seed: int) -> None:
        self._rng = np.random.default_rng([seed, 1])

    def rank(self, history: VisitHistory, legal: np.ndarray) -> Decision:
        scores = self._rng.random((history.n_episodes, N_ACTIONS))
        return decide(scores, legal)


class GreedyPolicy:
    """The legal neighbour with the highest R; ties broken by the seeded generator."""

    name = "greedy"

    def reset(self, scenario: Scenario, start_cells: np.ndarray, seed: int) -> None:
        self._rng = np.random.default_rng([seed, 2])
        self._next_cell, _ = transition_tables(scenario.grid.visitable)

    def rank(self, history: VisitHistory, legal: np.ndarray) -> Decision:
        targets = self._next_cell[history.cell]  # (N, 8)
        r_targets = np.stack(
            [history.relative_importance_at(targets[:, a]) for a in range(N_ACTIONS)], axis=1
        )
        tiebreak = self._rng.random(r_targets.shape)
        return decide(r_targets, legal, tiebreak)
