"""A mission flown by the real daemon against the simulated autopilot over loopback UDP."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import yaml

from asv_agent.mission.daemon import MissionDaemon, MissionSummary
from asv_agent.mission.dry_run import dry_run_config, free_udp_port, start_simulator
from asv_agent.mission.log import read_mission_log
from asv_agent.mission.service import prepare, run_mission
from asv_agent.sim.faults import FaultConfig

SPEEDUP = 2000.0


@dataclass
class Flight:
    sim: object  # SimulatedAutopilotThread
    task: asyncio.Task
    daemons: list[MissionDaemon]
    data_dir: Path

    @property
    def daemon(self) -> MissionDaemon:
        return self.daemons[0]

    def events(self, name: str | None = None) -> list[dict]:
        logs = sorted((self.data_dir / "missions").glob("*.jsonl"))
        if not logs:
            return []
        records = read_mission_log(logs[-1]).records
        return [r for r in records if name is None or r["event"] == name]

    async def wait_for(
        self,
        name: str,
        count: int = 1,
        timeout_s: float = 30.0,
        where: Callable[[dict], bool] | None = None,
        what: str | None = None,
    ) -> list[dict]:
        """The `name` events (those of them that `where` accepts), once there are `count`;
        `what` names them in the failure (`count × 'name' event` if not given)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = [e for e in self.events(name) if where is None or where(e)]
            if len(found) >= count:
                return found
            if self.task.done():
                self.task.result()  # raise what the daemon raised
                break
            await asyncio.sleep(0.02)
        what = what or f"{count} × {name!r} event"
        raise AssertionError(f"no {what} within {timeout_s} s")

    async def result(self, timeout_s: float = 60.0) -> MissionSummary:
        summary, _ = await asyncio.wait_for(self.task, timeout_s)
        return summary

    def sim_call(self, fn, *args):
        return self.sim.call(fn, *args)


@contextlib.asynccontextmanager
async def flying(
    tmp_path: Path,
    *,
    steps: int = 8,
    policy: str = "greedy",
    faults: FaultConfig | None = None,
    speedup: float = SPEEDUP,
    autopilot_changes: dict | None = None,
    **mission_changes,
):
    port = free_udp_port()
    config = dry_run_config(port=port, steps=steps, policy=policy, data_dir=tmp_path / "data")
    if mission_changes:
        config = replace(config, mission=replace(config.mission, **mission_changes))
    if autopilot_changes:
        config = replace(config, autopilot=replace(config.autopilot, **autopilot_changes))
    prepared = prepare(config)
    sim = start_simulator(prepared.scenario, port, speedup=speedup, faults=faults)
    daemons: list[MissionDaemon] = []
    task = asyncio.create_task(
        run_mission(prepared, time_scale=speedup, handle_signals=False, on_daemon=daemons.append)
    )
    flight = Flight(sim, task, daemons, Path(config.data_dir))
    try:
        yield flight
    finally:
        if not task.done():
            if daemons:
                daemons[0].request_stop("test over")
            with contextlib.suppress(Exception):
                await asyncio.wait_for(task, 20)
        sim.stop()


def write_daemon_config(tmp_path: Path, port: int, steps: int, log_fsync: bool = True) -> Path:
    """A config for `asv-agent run` against a simulated autopilot sending to `port`."""
    config = {
        "scenario": "ypacarai-nonhomogeneous",
        "policy": "greedy",
        "data_dir": str(tmp_path / "data"),
        "autopilot": {"url": f"udpin://127.0.0.1:{port}", "connect_timeout_s": 20.0},
        "mission": {"steps": steps},
        "log_fsync": log_fsync,
    }
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    return path
