"""`asv-agent --dry-run`: the real daemon path against the simulated autopilot, in-process.

The simulator runs on its own thread and event loop (like a real autopilot, it keeps going
whatever the daemon does) on a free loopback port; the daemon reaches it through MAVSDK over
UDP exactly as it reaches a PixHawk over serial.
"""

from __future__ import annotations

import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path

from asv_agent.lake.scenario import Scenario
from asv_agent.mission.config import AutopilotConfig, DaemonConfig, MissionConfig, SensorConfig
from asv_agent.mission.daemon import MissionSummary
from asv_agent.mission.service import SAMPLES_DB, prepare, run_mission

DEFAULT_SPEEDUP = 4000.0
BUNDLED_MODEL = (
    Path(__file__).resolve().parents[2] / "models" / "ddqn-demo-ypacarai-nonhomogeneous.pt"
)
FALLBACK_PLANNER = "lookahead"


@dataclass(frozen=True)
class DryRunResult:
    summary: MissionSummary
    data_dir: Path
    log_path: Path
    samples_path: Path
    policy: str


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def default_policy() -> str:
    """The bundled non-homogeneous model when it is there, else the strongest planner."""
    return str(BUNDLED_MODEL) if BUNDLED_MODEL.exists() else FALLBACK_PLANNER


def dry_run_config(
    *,
    port: int,
    steps: int = 300,
    policy: str | None = None,
    scenario: str = "ypacarai-nonhomogeneous",
    data_dir: str | Path | None = None,
    seed: int = 0,
) -> DaemonConfig:
    """The daemon's config for a simulated autopilot sending to 127.0.0.1:`port`."""
    directory = Path(data_dir) if data_dir else Path(tempfile.mkdtemp(prefix="asv-agent-dry-run-"))
    policy = policy or default_policy()
    if policy.endswith(".pt"):
        policy = str(Path(policy).resolve())  # the log names the model wherever replay runs
    return DaemonConfig(
        scenario=scenario,
        policy=policy,
        data_dir=directory,
        autopilot=AutopilotConfig(url=f"udpin://127.0.0.1:{port}", connect_timeout_s=15.0),
        mission=MissionConfig(steps=steps, policy_seed=seed),
        sensors=SensorConfig(source="mavlink"),
        log_fsync=False,  # a simulation; the boat's config keeps fsync on
    )


def start_simulator(
    scenario: Scenario,
    port: int,
    *,
    speedup: float = DEFAULT_SPEEDUP,
    faults=None,
    autopilot: str = "ardupilot",
    seed: int = 0,
    battery_capacity_ah: float | None = None,
):
    """The simulated autopilot on its own thread, armed, in the middle of the lake.

    `battery_capacity_ah`: None keeps the simulator's default battery.
    """
    from asv_agent.sim.autopilot import SimulatedAutopilotThread, loopback_endpoint
    from asv_agent.sim.config import SimConfig, default_home_deg
    from asv_agent.sim.faults import FaultConfig
    from asv_agent.sim.modes import Flavour

    home_lat, home_lon = default_home_deg(scenario)
    config = SimConfig(
        autopilot=Flavour(autopilot),
        endpoints=(loopback_endpoint("udpout", port),),
        speedup=speedup,
        home_lat_deg=home_lat,
        home_lon_deg=home_lon,
        scenario=scenario,
        faults=faults or FaultConfig(),
        seed=seed,
        start_armed=True,
        **({} if battery_capacity_ah is None else {"battery_capacity_ah": battery_capacity_ah}),
    )
    return SimulatedAutopilotThread(config).start()


async def dry_run(
    *,
    steps: int = 300,
    speedup: float = DEFAULT_SPEEDUP,
    policy: str | None = None,
    scenario: str = "ypacarai-nonhomogeneous",
    sim_config: str | None = None,
    data_dir: str | None = None,
    autopilot: str = "ardupilot",
    seed: int = 0,
) -> DryRunResult:
    from asv_agent.sim.faults import load_faults

    port = free_udp_port()
    config = dry_run_config(
        port=port, steps=steps, policy=policy, scenario=scenario, data_dir=data_dir, seed=seed
    )
    prepared = prepare(config)  # bad scenario or model: fail before starting anything
    faults = load_faults(sim_config) if sim_config else None
    sim = start_simulator(
        prepared.scenario, port, speedup=speedup, faults=faults, autopilot=autopilot, seed=seed
    )
    try:
        summary, log_path = await run_mission(prepared, time_scale=speedup)
    finally:
        sim.stop()
    directory = Path(config.data_dir)
    return DryRunResult(summary, directory, log_path, directory / SAMPLES_DB, config.policy)
