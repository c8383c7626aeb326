"""`asv-agent export`: a training run → TorchScript model file with its model card."""

from __future__ import annotations

import argparse

from asv_agent.cli.common import add_scenario_arguments, scenario_from_arguments


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write a run's network as TorchScript with its model card",
        description="Writes the run's network as TorchScript (taking raw uint8 states) with "
        "the model card embedded (model_card.json: scenario and grid hash, state format, "
        "action order, network, hyperparameters, training budget, evaluation). The model is "
        "evaluated as written, on paired episodes of --seed.",
    )
    parser.add_argument("run", help="the run folder given to `asv-agent train --out`")
    parser.add_argument("--out", required=True, help="the model file to write, e.g. models/x.pt")
    parser.add_argument(
        "--weights",
        choices=("best", "final"),
        default="best",
        help="best: selected on the run's eval seed (default); final: last",
    )
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes (20)")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (0)")
    add_scenario_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from asv_agent.lake.catalog import load_scenario
    from asv_agent.training.export import export_run
    from asv_agent.training.run import read_run_info

    run_dir = Path(args.run)
    if args.scenario or args.grid_csv:
        scenario = scenario_from_arguments(args)
    else:
        scenario = load_scenario(read_run_info(run_dir)["scenario"])
    card = export_run(run_dir, args.out, scenario, args.weights, args.episodes, args.seed)
    metrics = card["evaluation"]["metrics"]
    summary = ", ".join(
        f"{k} {metrics[k]['mean']:.2f}" for k in ("coverage", "t_eff", "avg_idleness", "reward")
    )
    print(
        f"wrote {args.out}: {card['policy_name']} on {scenario.name}; seed {args.seed}: {summary}"
    )
    return 0
