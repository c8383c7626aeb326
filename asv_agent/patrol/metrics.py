"""The episode metrics of SPEC eq. 9–14, computed from trajectories.

A trajectory is the cells of one episode from the start cell at t = 0 to the cell after the
last step (T + 1 cells). Metrics are a pure function of trajectories and the scenario, so the
evaluator, replay of a flown mission and anyone holding a trajectory file compute the same
figures.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from asv_agent.lake.scenario import Scenario

METRIC_NAMES = ("coverage", "t_eff", "h_eff", "reward", "avg_idleness", "worst_idleness")


@dataclass(frozen=True)
class EpisodeMetrics:
    """Per-episode metrics, each an array of shape (N,)."""

    coverage: np.ndarray
    t_mean: np.ndarray
    h_mean: np.ndarray
    t_eff: np.ndarray
    h_eff: np.ndarray
    avg_idleness: np.ndarray
    worst_idleness: np.ndarray
    reward: np.ndarray
    visit_counts: np.ndarray  # (N, n_cells): visits per cell, the start included

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean and standard deviation (population) of each metric over the episodes."""
        values = asdict(self)
        return {
            name: {"mean": float(np.mean(values[name])), "std": float(np.std(values[name]))}
            for name in METRIC_NAMES
        }


def importance_weights(scenario: Scenario) -> np.ndarray:
    """w(c) = R_abs0(c) / max R_abs0 (flat, float64; 0 off the lake)."""
    importance = scenario.importance.ravel().astype(np.float64)
    top = importance.max()
    return importance / top if top > 0 else importance


def episode_metrics(
    scenario: Scenario, trajectories: np.ndarray, rewards: np.ndarray | None = None
) -> EpisodeMetrics:
    """Metrics of N episodes from their trajectories, shape (N, T + 1) of flat cells."""
    trajectories = np.atleast_2d(np.asarray(trajectories, dtype=np.intp))
    n_episodes, n_points = trajectories.shape
    n_steps = n_points - 1
    visitable = scenario.grid.visitable.ravel()
    n_cells = visitable.size
    w = importance_weights(scenario)
    importance0 = scenario.importance.ravel().astype(np.float64)
    episodes = np.arange(n_episodes)

    # "Last visit" is 0 before the first, so idleness starts at 0 for every cell.
    last_visit = np.zeros((n_episodes, n_cells), dtype=np.int64)
    n_gaps = np.zeros((n_episodes, n_cells), dtype=np.int64)
    visit_counts = np.zeros((n_episodes, n_cells), dtype=np.int64)
    visit_counts[episodes, trajectories[:, 0]] = 1
    weighted_last_sum = np.zeros(n_episodes)  # Σ_c w(c) · last visit of c
    weighted_idleness_sum = np.zeros(n_episodes)
    worst = np.zeros(n_episodes, dtype=np.int64)
    w_total = w[visitable].sum()
    w_positive = w > 0

    for t in range(1, n_steps + 1):
        cells = trajectories[:, t]
        previous = last_visit[episodes, cells]
        # The idleness of a cell peaks just before it is visited again.
        peak = np.where(w_positive[cells], t - 1 - previous, 0)
        np.maximum(worst, peak, out=worst)
        weighted_last_sum += w[cells] * (t - previous)
        last_visit[episodes, cells] = t
        n_gaps[episodes, cells] += 1
        visit_counts[episodes, cells] += 1
        weighted_idleness_sum += t * w_total - weighted_last_sum

    final_idleness = np.where(w_positive & visitable, n_steps - last_visit, 0)
    worst = np.maximum(worst, final_idleness.max(axis=1))

    visited = visit_counts > 0
    coverage = (importance0 * visited).sum(axis=1) / importance0[visitable].sum()

    # μ(c): the gaps telescope from t = 0 to the last visit, one gap per visit at t ≥ 1.
    has_gap = n_gaps > 0
    mean_gap = np.divide(last_visit, n_gaps, out=np.zeros(last_visit.shape), where=has_gap)
    n_with_gap = has_gap.sum(axis=1)
    t_mean = np.divide(
        (mean_gap * w * has_gap).sum(axis=1),
        n_with_gap,
        out=np.full(n_episodes, np.nan),
        where=n_with_gap > 0,
    )
    deviation = np.where(has_gap, (mean_gap - t_mean[:, None] * w) ** 2, 0.0)
    h_mean = np.sqrt(
        np.divide(
            deviation.sum(axis=1), n_with_gap, out=np.full(n_episodes, np.nan), where=n_with_gap > 0
        )
    )
    avg_idleness = weighted_idleness_sum / (max(n_steps, 1) * visitable.sum())
    return EpisodeMetrics(
        coverage=coverage,
        t_mean=t_mean,
        h_mean=h_mean,
        t_eff=t_mean / coverage,
        h_eff=h_mean / coverage,
        avg_idleness=avg_idleness,
        worst_idleness=worst.astype(np.float64),
        reward=np.zeros(n_episodes) if rewards is None else np.asarray(rewards, np.float64),
        visit_counts=visit_counts,
    )
