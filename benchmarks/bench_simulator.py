"""Steps per second of the patrolling model, each step including RGB-2 rendering.

Times, in one run and on one core: the naive per-cell loop (the baseline), the Gymnasium
environment, and the batched simulator at several batch sizes. Prints a markdown table and
writes the figures as JSON.

    python benchmarks/bench_simulator.py [--scenario ypacarai-nonhomogeneous] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asv_agent.lake.catalog import load_scenario
from asv_agent.patrol.batch import BatchedPatrol, start_cells
from asv_agent.patrol.env import ASVPatrolEnv
from benchmarks.machine import cpu_model, write_record
from benchmarks.naive_model import NaivePatrol


def timed_steps(run_chunk, seconds: float) -> float:
    """Calls run_chunk() (which returns the steps it made) until `seconds` pass; steps/s."""
    run_chunk()  # warm-up
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        steps += run_chunk()
    return steps / (time.perf_counter() - start)


def bench_naive(scenario, seconds: float) -> float:
    n_cols = scenario.grid.shape[1]
    model = NaivePatrol(scenario.grid.visitable, scenario.importance)
    start = start_cells(scenario, 0, 1)[0]
    rng = np.random.default_rng(0)

    def chunk() -> int:
        model.reset(*divmod(int(start), n_cols))
        for action in rng.integers(0, 8, size=50):
            model.step(int(action))
            model.rgb2()
        return 50

    return timed_steps(chunk, seconds)


def bench_env(scenario, seconds: float) -> float:
    env = ASVPatrolEnv(scenario)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 8, size=scenario.episode_steps).tolist()
    seed = iter(range(10**9))

    def chunk() -> int:
        env.reset(seed=next(seed))
        for action in actions:
            env.step(action)
        return len(actions)

    return timed_steps(chunk, seconds)


def bench_batch(scenario, n_episodes: int, seconds: float) -> float:
    batch = BatchedPatrol(scenario, n_episodes)
    states = np.empty((n_episodes, *scenario.grid.shape, 3), dtype=np.uint8)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 8, size=(scenario.episode_steps, n_episodes))
    seed = iter(range(10**9))

    def chunk() -> int:
        batch.reset(start_cells(scenario, next(seed), n_episodes), out=states)
        for step_actions in actions:
            batch.step(step_actions, out=states)
        return actions.size

    return timed_steps(chunk, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="ypacarai-nonhomogeneous")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--batch-sizes", default="16,64,256,1024")
    parser.add_argument("--out", default="benchmarks/results/simulator.json")
    parser.add_argument("--core", type=int, help="the CPU to pin to (default: the last one)")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else sorted(os.sched_getaffinity(0))[-1]
        os.sched_setaffinity(0, {core})  # one core, for every simulator alike
    scenario = load_scenario(args.scenario)

    results = {"naive per-cell loop": bench_naive(scenario, args.seconds)}
    results["ASVPatrolEnv (single)"] = bench_env(scenario, args.seconds)
    for size in (int(s) for s in args.batch_sizes.split(",")):
        results[f"BatchedPatrol N={size}"] = bench_batch(scenario, size, args.seconds)

    baseline = results["naive per-cell loop"]
    print(f"scenario {scenario.name}, grid {scenario.grid.shape}, one core, RGB-2 every step\n")
    print("| simulator | steps/s | × naive |\n|---|---:|---:|")
    for name, rate in results.items():
        print(f"| {name} | {rate:,.0f} | {rate / baseline:,.1f} |")
    record = {
        "scenario": scenario.name,
        "machine": cpu_model(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "steps_per_s": results,
    }
    print()
    write_record(args.out, record)


if __name__ == "__main__":
    main()
