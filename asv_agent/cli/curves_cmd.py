"""`asv-agent plot-curves`: reward curves of one or more runs (DQL vs DDQL…) in one PNG."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "plot-curves",
        help="draw the reward curves of training runs into one PNG",
        description="Draws each run's mean episode reward per epoch, smoothed, and its greedy "
        "evaluations, on shared axes: DQL vs DDQL as in the paper's Figs. 15 and 18, nominal "
        "vs tuned as in Figs. 25 and 26.",
    )
    parser.add_argument("runs", nargs="+", help="run folders")
    parser.add_argument("--out", required=True, help="the PNG to write")
    parser.add_argument("--labels", help="comma-separated labels, one per run")
    parser.add_argument("--smooth", type=int, default=20, help="moving-average window (20)")
    parser.add_argument("--title", help="the figure title")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from asv_agent.errors import InputError
    from asv_agent.training.curves import plot_curves, read_curve

    labels = args.labels.split(",") if args.labels else [None] * len(args.runs)
    if len(labels) != len(args.runs):
        raise InputError("--labels", f"{len(labels)} labels for {len(args.runs)} runs")
    curves = [read_curve(run, label) for run, label in zip(args.runs, labels, strict=True)]
    print(f"wrote {plot_curves(curves, args.out, args.smooth, args.title)}")
    return 0
