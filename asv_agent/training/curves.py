"""Reward curves from runs' metrics.csv, in the manner of the paper's Figs. 15, 18, 25 and 26.

Each run is drawn as its mean episode reward per epoch (thin) and a moving average (thick);
the greedy evaluations on the selection seed, when the run made them, are dots. Several runs
(DQL vs DDQL, nominal vs tuned) share the axes. Needs matplotlib (the `research` extra).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asv_agent.errors import InputError
from asv_agent.training.run import METRICS_FILE, read_run

ALGO_LABELS = {"ddqn": "DDQL", "dqn": "DQL", "pg": "PG"}


@dataclass(frozen=True)
class Curve:
    label: str
    epoch: np.ndarray
    env_steps: np.ndarray
    reward: np.ndarray  # mean training episode reward per epoch
    eval_epoch: np.ndarray
    eval_reward: np.ndarray


def read_curve(run_dir: str | Path, label: str | None = None) -> Curve:
    run_dir = Path(run_dir)
    config = read_run(run_dir)
    path = run_dir / METRICS_FILE
    try:
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle))
    except OSError as error:
        raise InputError(str(path), f"cannot read the training log: {error}") from None
    if not rows:
        raise InputError(str(path), "has no epochs yet")
    epoch = np.array([int(r["epoch"]) for r in rows])
    evaluated = [r for r in rows if r.get("eval_reward")]
    return Curve(
        label=label or f"{ALGO_LABELS[config.algo]} ({run_dir.name})",
        epoch=epoch,
        env_steps=np.array([int(r["env_steps"]) for r in rows]),
        reward=np.array([float(r["reward_mean"]) for r in rows]),
        eval_epoch=np.array([int(r["epoch"]) for r in evaluated]),
        eval_reward=np.array([float(r["eval_reward"]) for r in evaluated]),
    )


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to `window` values (shorter at the start), same length."""
    window = max(1, min(window, values.size))
    sums = np.cumsum(np.insert(values, 0, 0.0))
    counts = np.minimum(np.arange(1, values.size + 1), window)
    return (sums[1:] - sums[np.arange(values.size) + 1 - counts]) / counts


def plot_curves(
    curves: list[Curve], out: str | Path, smooth: int = 20, title: str | None = None
) -> Path:
    """Draw the curves into a PNG and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    figure, axes = plt.subplots(figsize=(8, 4.5), dpi=120)
    for k, curve in enumerate(curves):
        colour = f"C{k}"
        axes.plot(curve.epoch, curve.reward, color=colour, alpha=0.25, linewidth=0.8)
        axes.plot(
            curve.epoch, moving_average(curve.reward, smooth), color=colour, label=curve.label
        )
        if curve.eval_epoch.size:
            axes.plot(
                curve.eval_epoch,
                curve.eval_reward,
                "o",
                color=colour,
                markersize=3,
                label=f"{curve.label}, greedy on selection seed",
            )
    axes.set_xlabel("epoch")
    axes.set_ylabel("episode reward (mean over the epoch's episodes)")
    axes.set_title(title or "Reward through training")
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out)
    plt.close(figure)
    return out
