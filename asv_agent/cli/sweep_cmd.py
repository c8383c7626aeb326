"""`asv-agent sweep`: hyperparameter search on Optuna, one or many workers on one study."""

from __future__ import annotations

import argparse
from pathlib import Path

from asv_agent.cli.common import add_scenario_arguments, scenario_from_arguments


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="search the trainers' hyperparameters with Optuna (pruning on the learning curve)",
        description="Runs --trials trials of an Optuna study. The default storage, a SQLite "
        "file, serves the workers of one machine; give every worker the same database URL "
        "(e.g. postgresql://user:pass@host/db) and --study to share a study between machines.",
    )
    add_scenario_arguments(parser)
    parser.add_argument("--trials", type=int, required=True)
    parser.add_argument("--storage", default="sqlite:///runs/sweep.db", help="an Optuna URL")
    parser.add_argument("--study", default="asv-agent", help="study name shared by the workers")
    parser.add_argument("--preset", default="fast-cpu", help="the base config of every trial")
    parser.add_argument("--epochs-per-trial", type=int, default=60)
    parser.add_argument("--evaluations-per-trial", type=int, default=6, help="pruning points")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--out", default="runs/sweeps", help="where each trial's run goes")
    parser.add_argument("--seed", type=int, default=0)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from asv_agent.errors import InputError
    from asv_agent.training.config import preset
    from asv_agent.training.sweep import run_sweep

    for name in ("trials", "epochs_per_trial", "evaluations_per_trial", "eval_episodes"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')}", "must be at least 1")
    scenario = scenario_from_arguments(args)
    base = replace(
        preset(args.preset),
        epochs=args.epochs_per_trial,
        eval_every_epochs=max(1, args.epochs_per_trial // args.evaluations_per_trial),
        eval_episodes=args.eval_episodes,
        seed=args.seed,
        device="cpu",
    )
    if args.storage.startswith("sqlite:///"):
        Path(args.storage.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
    out = Path(args.out) / args.study
    study = run_sweep(
        scenario, base, trials=args.trials, storage=args.storage, study_name=args.study,
        runs_dir=out, seed=args.seed,
    )  # fmt: skip
    finished = [t for t in study.trials if t.value is not None]
    print(f"study {args.study}: {len(study.trials)} trials, {len(finished)} finished")
    if finished:
        best = study.best_trial
        print(f"best trial {best.number}: reward {best.value:.2f} with {best.params}")
    return 0
