"""The policy interface that the evaluator, replay and the onboard daemon call.

A policy ranks all 8 actions of every episode in a `VisitHistory` from best to worst: the
ranking that the daemon walks when the autopilot or the geofence rejects a waypoint. Illegal
actions rank last. With the ranking come the scores it was made from (higher is better, −inf
for an illegal move), which the mission log records: Q-values for a DQN, planned returns for a
planner.

Policies are batched (N episodes at once) so that the evaluator runs them on the batched
simulator; the daemon uses N = 1.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from asv_agent.lake.scenario import Scenario
from asv_agent.patrol.actions import N_ACTIONS
from asv_agent.patrol.history import VisitHistory

ILLEGAL_SCORE = -np.inf


class Decision(NamedTuple):
    """One ranking per episode."""

    ranking: np.ndarray  # int64 (N, 8): actions best → worst, illegal ones last
    scores: np.ndarray  # float64 (N, 8): higher is better, ILLEGAL_SCORE for illegal moves


@runtime_checkable
class Policy(Protocol):
    """Ranks actions. `reset` starts N episodes; `rank` is called once per step."""

    name: str

    def reset(self, scenario: Scenario, start_cells: np.ndarray, seed: int) -> None:
        """Prepare for N episodes starting on `start_cells` (flat), seeded for tie-breaks."""
        ...

    def rank(self, history: VisitHistory, legal: np.ndarray) -> Decision:
        """Rank the actions of every episode; `legal` (N, 8) is the action mask."""
        ...


def rank_actions(scores: np.ndarray, tiebreak: np.ndarray | None = None) -> np.ndarray:
    """All 8 actions of every episode, best → worst (int64, shape (N, 8)).

    Equal scores are ordered by `tiebreak` (higher first) when given, else by action number.
    Illegal actions (−inf) come last.
    """
    scores = np.atleast_2d(scores)
    if tiebreak is None:
        tiebreak = np.zeros_like(scores)
    # lexsort sorts by the last key first; both keys are negated for a descending order.
    order = np.lexsort((-np.atleast_2d(tiebreak), -scores), axis=-1)
    return order.astype(np.int64)


def mask_illegal(scores: np.ndarray, legal: np.ndarray) -> np.ndarray:
    return np.where(legal, scores, ILLEGAL_SCORE)


def decide(scores: np.ndarray, legal: np.ndarray, tiebreak: np.ndarray | None = None) -> Decision:
    """Mask the illegal moves and rank: the last step of every policy."""
    if scores.shape != legal.shape or scores.shape[-1] != N_ACTIONS:
        raise ValueError(f"a policy must score (N, 8) actions, got {scores.shape}")
    masked = mask_illegal(scores, legal)
    return Decision(rank_actions(masked, tiebreak), masked)
