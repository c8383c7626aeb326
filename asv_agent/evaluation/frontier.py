"""How good can a 300-step trajectory be on T_eff and average idleness at once?

The shipped policies are judged on both metrics, which pull against each other: T_eff rewards
many short revisits (μ = last visit ÷ visits), average idleness rewards revisiting the oldest
cells. This module searches trajectories directly on the two metrics, with no reward and no
policy in the way, to show which pairs (T_eff, idleness) are reachable from a start cell.

The search is simulated annealing over whole trajectories. A move re-routes one stretch of the
path: it keeps the cells before `i` and from `j` on, and draws a new random legal walk of the
same length between them (or, at the end, a free walk). Staying put is a legal step only where
the cell has an illegal move, because that is the only way the boat can stay. The objective is
`max(T_eff / T_bar, idleness / I_bar)`: below 1 means both bars are beaten.

An annealing run is evidence, not proof: a bar it cannot reach may still be reachable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asv_agent.lake.scenario import Scenario
from asv_agent.patrol.actions import transition_tables
from asv_agent.patrol.metrics import episode_metrics
from asv_agent.policy.paths import distance_matrix


@dataclass(frozen=True)
class FrontierResult:
    trajectory: np.ndarray  # (T + 1,) flat cells, the start first
    t_eff: float
    avg_idleness: float
    objective: float  # max(t_eff / t_bar, avg_idleness / i_bar)
    iterations: int


class _Walks:
    """Random legal walks of an exact length between two cells (stays where the boat can)."""

    def __init__(self, scenario: Scenario) -> None:
        visitable = scenario.grid.visitable
        next_cell, _ = transition_tables(visitable)
        self.distances = distance_matrix(visitable)
        # Each cell's distinct successors; the cell itself appears when some move is illegal.
        self.successors = [np.unique(next_cell[c]) for c in range(visitable.size)]

    def between(self, rng: np.random.Generator, source: int, target: int, steps: int):
        """`steps` cells after `source`, the last being `target`; None when no walk exists."""
        if not 0 <= self.distances[source, target] <= steps:
            return None
        path, cell = [], source
        for remaining in range(steps - 1, -1, -1):
            options = self.successors[cell]
            reach = self.distances[options, target]
            options = options[(reach >= 0) & (reach <= remaining)]
            if options.size == 0:
                return None
            cell = int(rng.choice(options))
            path.append(cell)
        return path

    def free(self, rng: np.random.Generator, source: int, steps: int) -> list[int]:
        path, cell = [], source
        for _ in range(steps):
            cell = int(rng.choice(self.successors[cell]))
            path.append(cell)
        return path


def anneal(
    scenario: Scenario,
    initial: np.ndarray,
    t_bar: float,
    idleness_bar: float,
    iterations: int = 20_000,
    max_stretch: int = 24,
    start_temperature: float = 5e-4,
    end_temperature: float = 1e-6,
    seed: int = 0,
) -> FrontierResult:
    """Anneal chains started from `initial` ((K, T + 1) trajectories sharing one start cell).

    The K chains move in lockstep so that their metrics come from one vectorised call per
    iteration. Returns the best trajectory any chain visited. The temperatures are in units of
    the objective: one re-routed stretch moves it by about 1e-3 on the Ypacaraí grid, and
    hotter starts (1e-2) wander off and end worse.
    """
    rng = np.random.default_rng(seed)
    walks = _Walks(scenario)
    current = np.array(np.atleast_2d(initial), dtype=np.int64)
    n_chains, n_points = current.shape
    if not (current[:, 0] == current[0, 0]).all():
        raise ValueError("every initial trajectory must start on the same cell")

    def objective(trajectories: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = episode_metrics(scenario, trajectories)
        return np.maximum(m.t_eff / t_bar, m.avg_idleness / idleness_bar), m.t_eff, m.avg_idleness

    score, _, _ = objective(current)
    best_index = int(np.argmin(score))
    best, best_score = current[best_index].copy(), float(score[best_index])
    cooling = (end_temperature / start_temperature) ** (1.0 / max(iterations - 1, 1))
    temperature = start_temperature
    proposal = current.copy()
    for _ in range(iterations):
        proposal[:] = current
        for k in range(n_chains):
            length = int(rng.integers(2, max_stretch + 1))
            i = int(rng.integers(0, n_points - 1))
            j = i + length
            if j >= n_points - 1:
                proposal[k, i + 1 :] = walks.free(rng, int(current[k, i]), n_points - 1 - i)
                continue
            stretch = walks.between(rng, int(current[k, i]), int(current[k, j]), length)
            if stretch is not None:
                proposal[k, i + 1 : j + 1] = stretch
        new_score, _, _ = objective(proposal)
        worsening = np.maximum(new_score - score, 0.0)  # Metropolis: better always passes
        accept = rng.random(n_chains) < np.exp(-worsening / temperature)
        current[accept] = proposal[accept]
        score = np.where(accept, new_score, score)
        k = int(np.argmin(score))
        if score[k] < best_score:
            best, best_score = current[k].copy(), float(score[k])
        temperature *= cooling
    _, t_eff, idleness = objective(best[None, :])
    return FrontierResult(
        trajectory=best,
        t_eff=float(t_eff[0]),
        avg_idleness=float(idleness[0]),
        objective=best_score,
        iterations=iterations,
    )
