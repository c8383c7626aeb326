"""One decision of the daemon, as pure functions: from the visit history to waypoints.

GPS fix → cell → VisitHistory.apply (the same core as training) → RGB-2 → policy ranking →
keep the moves that are legal and whose target lies inside the geofence → waypoints, best
first. The shell (`daemon`) uploads them in that order until the autopilot accepts one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from asv_agent.lake.grid import LakeGrid
from asv_agent.patrol.actions import Action
from asv_agent.patrol.history import VisitHistory
from asv_agent.patrol.render import render_rgb2
from asv_agent.policy.base import Decision, Policy


@dataclass(frozen=True)
class Waypoint:
    action: int
    cell: int  # flat index of the target cell
    row: int
    col: int
    lat_deg: float
    lon_deg: float


@dataclass(frozen=True)
class DecisionRecord:
    """What the mission log keeps of a decision, enough for replay to check it."""

    state_sha256: str
    scores: list[float | None]  # per action; None for −inf (illegal)
    ranking: list[int]
    candidates: list[Waypoint]  # legal, inside the fence, best first
    dropped_by_fence: list[int]  # legal actions whose target lies outside the geofence


def state_sha256(history: VisitHistory) -> str:
    """Hash of the RGB-2 state (bytes, HWC) of episode 0: what the policy saw."""
    return hashlib.sha256(render_rgb2(history)[0].tobytes()).hexdigest()


def decide(
    history: VisitHistory,
    policy: Policy,
    next_cell: np.ndarray,
    legal: np.ndarray,
    inside_fence: np.ndarray,
    grid: LakeGrid,
) -> DecisionRecord:
    """Rank the actions from the agent's cell and turn the usable ones into waypoints.

    `next_cell`, `legal` are the transition tables; `inside_fence` (flat bool) says which cell
    centres are inside the geofence.
    """
    cell = int(history.cell[0])
    decision: Decision = policy.rank(history, legal[cell][None])
    ranking = [int(a) for a in decision.ranking[0]]
    kept, dropped = split_by_fence(cell, ranking, next_cell, legal, inside_fence)
    candidates = []
    n_cols = grid.shape[1]
    for action in kept:
        target = int(next_cell[cell, action])
        row, col = divmod(target, n_cols)
        lat, lon = grid.georef.cell_centre_latlon(row, col)
        candidates.append(Waypoint(action, target, row, col, float(lat), float(lon)))
    scores = logged_scores(decision.scores[0])
    return DecisionRecord(state_sha256(history), scores, ranking, candidates, dropped)


def split_by_fence(
    cell: int,
    ranking: Sequence[int],
    next_cell: np.ndarray,
    legal: np.ndarray,
    inside_fence: np.ndarray,
) -> tuple[list[int], list[int]]:
    """The legal actions of `ranking` from `cell`, in its order: (kept, whose target lies
    inside the geofence; dropped, whose target lies outside). The illegal ones are neither."""
    kept, dropped = [], []
    for action in ranking:
        if legal[cell, action]:
            (kept if inside_fence[next_cell[cell, action]] else dropped).append(action)
    return kept, dropped


def logged_scores(scores: np.ndarray) -> list[float | None]:
    """One ranking's scores as the log writes them: None for −inf (illegal)."""
    return [None if not np.isfinite(s) else float(s) for s in scores]


def action_name(action: int) -> str:
    return Action(action).name
