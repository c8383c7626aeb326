"""Evaluation results as tables, JSON and CSV (schemas in docs/evaluation.md)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np

from asv_agent.evaluation.runner import EvaluationResult
from asv_agent.patrol.metrics import METRIC_NAMES

JSON_SCHEMA_VERSION = 1


def result_record(result: EvaluationResult) -> dict:
    """The JSON object of one evaluation."""
    per_episode = {name: getattr(result.metrics, name).tolist() for name in METRIC_NAMES}
    return {
        "schema_version": JSON_SCHEMA_VERSION,
        "scenario": result.scenario.name,
        "scenario_hash": result.scenario.hash,
        "policy": result.policy_name,
        "episodes": int(result.trajectories.shape[0]),
        "episode_steps": int(result.trajectories.shape[1] - 1),
        "seed": result.seed,
        "metrics": result.metrics.summary(),
        "per_episode": per_episode,
        "wall_s": result.wall_s,
        "decision_ms": {
            "median": float(np.median(result.decision_s) * 1e3),
            "p99": float(np.percentile(result.decision_s, 99) * 1e3),
        },
    }


def to_json(result: EvaluationResult) -> str:
    return json.dumps(result_record(result), indent=2)


def to_csv(result: EvaluationResult) -> str:
    """One row per episode, then nothing else: easy to load in a spreadsheet."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["episode", "start_row", "start_col", *METRIC_NAMES])
    n_cols = result.scenario.grid.shape[1]
    for k in range(result.trajectories.shape[0]):
        row, col = divmod(int(result.trajectories[k, 0]), n_cols)
        values = [f"{getattr(result.metrics, name)[k]:.6g}" for name in METRIC_NAMES]
        writer.writerow([k, row, col, *values])
    return buffer.getvalue()


def to_table(result: EvaluationResult) -> str:
    summary = result.metrics.summary()
    lines = [
        f"scenario {result.scenario.name}, policy {result.policy_name}, "
        f"{result.trajectories.shape[0]} episodes × {result.trajectories.shape[1] - 1} steps, "
        f"seed {result.seed}",
        "",
        f"{'metric':<16}{'mean':>12}{'std':>12}",
    ]
    for name in METRIC_NAMES:
        lines.append(f"{name:<16}{summary[name]['mean']:>12.3f}{summary[name]['std']:>12.3f}")
    lines.append(f"\nwall time {result.wall_s:.2f} s")
    return "\n".join(lines)


def trajectories_record(result: EvaluationResult) -> dict:
    """Every episode's cells as [row, col]: the start (t = 0) to the cell after the last step."""
    n_cols = result.scenario.grid.shape[1]
    rows, cols = np.divmod(result.trajectories, n_cols)
    episodes = np.stack([rows, cols], axis=-1).tolist()
    return {
        "schema_version": JSON_SCHEMA_VERSION,
        "scenario": result.scenario.name,
        "scenario_hash": result.scenario.hash,
        "policy": result.policy_name,
        "seed": result.seed,
        "episodes": episodes,
    }
