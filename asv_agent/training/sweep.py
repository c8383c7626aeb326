"""Hyperparameter search on Optuna: the paper's study (batch size, ε-decay, learning rate, network
size) plus our own knobs, with pruning on the learning curve.

The storage is any URL Optuna takes: a local SQLite file serves one machine; a database server
(`postgresql://user:pass@host/db`) lets workers on many machines share one study — start
`asv-agent sweep` with the same `--storage` and `--study` on each. Trials are pruned by
Optuna's median rule on the greedy evaluations that the trainer makes every
`eval_every_epochs`; the objective is the best evaluation reward (seed `eval_seed`, never the
reporting seed 0).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import optuna
import sqlalchemy

from asv_agent.lake.scenario import Scenario
from asv_agent.training.config import TrainConfig
from asv_agent.training.run import EpochReport, train

SEARCH_SPACE = {
    "batch_size": (32, 64, 128, 256),  # the paper's Fig. 20(a) values, 512 left out (memory)
    "eps_decay_per_epoch": (0.0007, 0.001, 0.002, 0.005, 0.01),  # the paper's three, and faster
    "network": ("paper-net1", "paper-net2", "paper-net3", "ego-cnn", "ego-dueling"),
}


def suggest_config(trial: optuna.Trial, base: TrainConfig) -> TrainConfig:
    """One point of the search space, on top of the base preset."""
    return replace(
        base,
        batch_size=trial.suggest_categorical("batch_size", SEARCH_SPACE["batch_size"]),
        eps_decay_per_epoch=trial.suggest_categorical(
            "eps_decay_per_epoch", SEARCH_SPACE["eps_decay_per_epoch"]
        ),
        learning_rate=trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        network=trial.suggest_categorical("network", SEARCH_SPACE["network"]),
        n_step=trial.suggest_int("n_step", 1, 5),
        update_every=trial.suggest_int("update_every", 1, 4),
        target_copy_epochs=trial.suggest_int("target_copy_epochs", 1, 8),
    )


def objective(scenario: Scenario, base: TrainConfig, runs_dir: Path):
    def run_trial(trial: optuna.Trial) -> float:
        config = suggest_config(trial, base)
        trial.set_user_attr("config", config.to_dict())

        def on_epoch(report: EpochReport) -> None:
            if report.evaluation is None:
                return
            trial.report(report.evaluation["reward"], report.epoch)
            if trial.should_prune():
                raise optuna.TrialPruned

        result = train(config, scenario, runs_dir / f"trial-{trial.number:04d}", on_epoch=on_epoch)
        if result.best is None:
            raise optuna.TrialPruned  # no evaluation happened: nothing to compare
        return float(result.best["metrics"]["reward"])

    return run_trial


def open_storage(url: str) -> optuna.storages.BaseStorage | str:
    """SQLite is shared by several worker processes: let a writer wait for the lock
    (SQLite's default of 5 s is too short while another worker commits a trial)."""
    if not url.startswith("sqlite:"):
        return url
    # Two workers starting together can both try to create the schema; the loser sees the
    # other's tables a moment later.
    for attempt in range(5):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
        except sqlalchemy.exc.SQLAlchemyError:
            if attempt == 4:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def run_sweep(
    scenario: Scenario,
    base: TrainConfig,
    *,
    trials: int,
    storage: str,
    study_name: str,
    runs_dir: Path,
    seed: int = 0,
) -> optuna.Study:
    """Run `trials` trials of the shared study (created on first use); returns the study."""
    study = optuna.create_study(
        study_name=study_name,
        storage=open_storage(storage),
        direction="maximize",
        load_if_exists=True,
        sampler=optuna.samplers.TPESampler(seed=seed),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=2, n_warmup_steps=0),
    )
    study.optimize(objective(scenario, base, runs_dir), n_trials=trials, gc_after_trial=True)
    return study
