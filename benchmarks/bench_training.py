"""What each speed choice of the trainer buys, measured: updates, threads, collection, epochs.

- one DDQN gradient step (3 forward passes, 1 backward, Adam) per network and batch size, with
  1 and 2 torch threads, and again while another process keeps one core busy;
- environment steps per second of the collection loop (batched simulator, ε-greedy forward
  pass, replay insertion) per number of environments, without updates;
- the wall time of one epoch for the paper's schedule (Algorithm 1: one environment, one
  update per step) and for the `fast-cpu` preset, and what the full schedules would take.

Every figure is the best of several repeats, so that a neighbour's burst on a shared machine
costs less; the load average at the start is recorded with them.

    python benchmarks/bench_training.py [--quick] [--out benchmarks/results/training.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asv_agent.lake.catalog import load_scenario
from asv_agent.training.config import PRESETS
from asv_agent.training.dqn import DqnLearner
from benchmarks.machine import cpu_model, write_record


def best_of(function, repeats: int, calls: int) -> float:
    """Seconds per call of `function`: the best mean over `repeats` runs of `calls` calls."""
    function()  # warm-up (allocations, oneDNN kernel choice)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def learner(scenario, **changes) -> DqnLearner:
    config = dataclasses.replace(PRESETS["fast-cpu"], learning_starts=10**9, **changes)
    return DqnLearner(config, scenario, torch.device("cpu"))


def bench_updates(scenario, networks, batch_sizes, threads, repeats) -> list[dict]:
    rows = []
    for n_threads in threads:
        torch.set_num_threads(n_threads)
        for network in networks:
            for batch_size in batch_sizes:
                subject = learner(
                    scenario, network=network, batch_size=batch_size, memory_size=20_000
                )
                subject.run_epoch(0)  # fill the replay memory (no updates)
                seconds = best_of(subject.update, repeats, calls=5)
                params = sum(p.numel() for p in subject.online.parameters())
                rows.append(
                    {
                        "network": network,
                        "parameters": params,
                        "batch_size": batch_size,
                        "threads": n_threads,
                        "update_ms": 1e3 * seconds,
                        "us_per_sample": 1e6 * seconds / batch_size,
                    }
                )
                print(
                    f"update {network:>10} {params:>9,} params batch {batch_size:>3} "
                    f"threads {n_threads}: {1e3 * seconds:7.1f} ms",
                    flush=True,
                )
    return rows


def bench_with_neighbour(scenario, repeats) -> list[dict]:
    """Update times, 1 vs 2 threads, while another process keeps one core busy.

    This is the normal state of a shared 2-core machine (and of a boat computer running the
    mission daemon next to a training job).
    """
    neighbour = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        return [
            {**row, "neighbour": "one busy core"}
            for row in bench_updates(scenario, ["paper-cnn", "ego-dueling"], [128], [1, 2], repeats)
        ]
    finally:
        neighbour.kill()
        neighbour.wait()


def bench_collection(scenario, n_envs_list, repeats) -> list[dict]:
    torch.set_num_threads(1)
    rows = []
    for n_envs in n_envs_list:
        for epsilon, label in ((1.0, "random actions"), (0.0, "greedy (forward pass)")):
            subject = learner(scenario, n_envs=n_envs, memory_size=max(20_000, 4 * n_envs * 300))
            subject.config = dataclasses.replace(
                subject.config, eps_start=epsilon, eps_floor=epsilon
            )
            seconds = best_of(lambda s=subject: s.run_epoch(0), repeats, calls=1)
            steps_per_s = n_envs * scenario.episode_steps / seconds
            rows.append({"n_envs": n_envs, "actions": label, "env_steps_per_s": steps_per_s})
            print(
                f"collect n_envs {n_envs:>3} {label:>22}: {steps_per_s:>10,.0f} steps/s", flush=True
            )
    return rows


def bench_epochs(scenario, repeats) -> dict:
    """Wall time of one training epoch (with updates) for the paper's and the fast schedule."""
    torch.set_num_threads(1)
    out = {}
    schedules = {
        "paper-table8 (paper-cnn, 1 env, 1 update/step, batch 128)": PRESETS["paper-table8"],
        "fast-cpu": PRESETS["fast-cpu"],
    }
    for label, config in schedules.items():
        subject = DqnLearner(
            dataclasses.replace(config, learning_starts=config.batch_size),
            scenario,
            torch.device("cpu"),
        )
        subject.run_epoch(0)  # fills the memory past learning_starts
        epoch_s = best_of(lambda s=subject: s.run_epoch(1), max(1, repeats // 2), calls=1)
        full_h = epoch_s * config.epochs / 3600
        out[label] = {
            "epoch_s": epoch_s,
            "epochs": config.epochs,
            "env_steps": config.epochs * config.n_envs * scenario.episode_steps,
            "updates": config.epochs * scenario.episode_steps // config.update_every,
            "full_schedule_h": full_h,
        }
        print(
            f"epoch {label}: {epoch_s:.1f} s → {config.epochs} epochs ≈ {full_h:.2f} h", flush=True
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="ypacarai-homogeneous")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and sizes")
    parser.add_argument("--out", default="benchmarks/results/training.json")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    repeats = 2 if args.quick else 4
    load_before = os.getloadavg()
    networks = ["paper-cnn", "paper-net3", "paper-net2", "ego-cnn", "ego-dueling"]
    record = {
        "scenario": scenario.name,
        "grid": list(scenario.grid.shape),
        "machine": {
            "processor": cpu_model(),
            "cpu_count": os.cpu_count(),
            "torch": torch.__version__,
            "load_average_at_start": load_before,
            "note": "shared 2-core machine: other jobs ran at the same time, so the figures "
            "are pessimistic; each is the best of several repeats",
        },
        "updates": bench_updates(
            scenario, networks, [32, 128] if args.quick else [32, 64, 128, 256], [1, 2], repeats
        ),
        "updates_with_a_busy_neighbour": bench_with_neighbour(scenario, repeats),
        "collection": bench_collection(scenario, [1, 16, 64], repeats),
        "epochs": bench_epochs(scenario, repeats),
        "load_average_at_end": os.getloadavg(),
    }
    write_record(args.out, record)


if __name__ == "__main__":
    main()
