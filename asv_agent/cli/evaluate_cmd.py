"""`asv-agent evaluate`: paired-seed episodes of one policy, and their metrics."""

from __future__ import annotations

import argparse
import json

from asv_agent.cli.common import add_scenario_arguments, scenario_from_arguments, write_text
from asv_agent.cli.progress import ProgressBar


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="run a policy for N paired episodes and report the SPEC's metrics",
        description="Runs a policy for N paired-seed episodes (episode k of every policy "
        "starts on the same cell) and reports the mean and standard deviation of coverage, "
        "T_eff, H_eff, reward, avg_idleness and worst_idleness.",
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--policy", required=True, help="a built-in planner name or a model file (*.pt)"
    )
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--format", choices=("table", "json", "csv"), default="table")
    parser.add_argument("--out", help="write the report here instead of stdout")
    parser.add_argument("--trajectories", help="write every episode's cells to this JSON file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from asv_agent.errors import InputError
    from asv_agent.evaluation import formats
    from asv_agent.evaluation.runner import evaluate_policy
    from asv_agent.policy.factory import make_policy

    if args.episodes < 1:
        raise InputError("--episodes", f"must be at least 1, got {args.episodes}")
    scenario = scenario_from_arguments(args)
    policy = make_policy(args.policy, scenario)
    progress = ProgressBar(f"{policy.name} on {scenario.name}")
    result = evaluate_policy(scenario, policy, args.episodes, args.seed, progress)
    render = {"table": formats.to_table, "json": formats.to_json, "csv": formats.to_csv}
    report = render[args.format](result)
    if args.out:
        write_text(args.out, report + "\n")
    else:
        print(report)
    if args.trajectories:
        write_text(args.trajectories, json.dumps(formats.trajectories_record(result)) + "\n")
    return 0
