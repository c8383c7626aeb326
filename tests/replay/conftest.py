"""Mission logs flown for the replay tests: the real daemon against the simulated autopilot."""

from __future__ import annotations

import asyncio
import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from asv_agent.lake.catalog import load_scenario
from asv_agent.mission.dry_run import dry_run

SCENARIO_NAME = "ypacarai-nonhomogeneous"
STEPS = 10


@dataclass(frozen=True)
class Flown:
    log: Path
    policy: str
    steps: int


def fly(folder: Path, policy: str, steps: int = STEPS, seed: int = 0) -> Flown:
    result = asyncio.run(dry_run(steps=steps, policy=policy, data_dir=str(folder), seed=seed))
    assert result.summary.steps == steps, result.summary
    return Flown(result.log_path, policy, steps)


def untrained_model(folder: Path, network_name: str = "ego-cnn") -> Path:
    """A model file of an untrained network (seeded) with a card for the built-in lake."""
    import torch

    from asv_agent.patrol.actions import Action
    from asv_agent.policy.dqn import CARD_SCHEMA_VERSION, MODEL_CARD_FILE, quiet_torchscript
    from asv_agent.training.networks import build_network

    scenario = load_scenario(SCENARIO_NAME)
    torch.manual_seed(0)
    network = build_network(network_name, scenario.grid.shape).eval()
    card = {
        "schema_version": CARD_SCHEMA_VERSION,
        "policy_name": "untrained",
        "scenario": {"name": scenario.name, "hash": scenario.hash},
        "state": {"format": "rgb2", "layout": "HWC", "dtype": "uint8"},
        "actions": [a.name for a in Action],
        "output": "q_values",
    }
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "untrained.pt"
    with quiet_torchscript():
        torch.jit.save(
            torch.jit.script(network), str(path), _extra_files={MODEL_CARD_FILE: json.dumps(card)}
        )
    return path


@pytest.fixture(scope="session")
def greedy_flight(tmp_path_factory) -> Flown:
    return fly(tmp_path_factory.mktemp("greedy"), "greedy")


@pytest.fixture(scope="session")
def lookahead_flight(tmp_path_factory) -> Flown:
    return fly(tmp_path_factory.mktemp("lookahead"), "lookahead")


@pytest.fixture(scope="session")
def model_flight(tmp_path_factory) -> Flown:
    folder = tmp_path_factory.mktemp("model")
    return fly(folder / "data", str(untrained_model(folder / "models")))


def read_events(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


def write_events(path: Path, events: list[dict]) -> Path:
    path.write_text("".join(json.dumps(e) + "\n" for e in events))
    return path
