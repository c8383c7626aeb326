"""MAVProxy, the ArduPilot ground station, connects to the simulator, lists its mission and
watches the boat fly it. Skipped when MAVProxy is not installed."""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time

import pytest

from asv_agent.sim import Endpoint, SimConfig, SimulatedAutopilotThread
from tests.sim.sim_helpers import HOME, free_udp_port, mission_at_offsets

pytest.importorskip("MAVProxy", reason="MAVProxy is not installed")

TIMEOUT_S = 20.0


class MavProxy:
    """mavproxy.py on a pipe: write commands, wait for lines."""

    def __init__(self, master: str, workdir) -> None:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self.process = subprocess.Popen(
            [
                sys.executable, "-m", "MAVProxy.mavproxy", f"--master={master}",
                f"--state-basedir={workdir}", "--default-modules=link,wp,mode,arm,cmdlong",
            ],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            cwd=workdir, env=env, text=True,
        )  # fmt: skip
        self.lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.put(line)

    def send(self, command: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(command + "\n")
        self.process.stdin.flush()

    def wait_for(self, text: str) -> str:
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.5)
            except queue.Empty:
                continue
            self.output.append(line)
            if text in line:
                return line
        raise AssertionError(
            f"MAVProxy never printed {text!r}; it printed:\n{''.join(self.output)}"
        )

    def close(self) -> None:
        self.process.kill()
        self.process.wait(timeout=10)


def test_mavproxy_lists_the_mission_and_sees_the_boat_reach_it(tmp_path):
    port = free_udp_port()
    config = SimConfig(
        endpoints=(Endpoint("udpout", "127.0.0.1", port),),
        home_lat_deg=HOME[0],
        home_lon_deg=HOME[1],
        speedup=100.0,
        start_armed=True,
    )
    items = mission_at_offsets([(80, 0), (80, 80)])
    with SimulatedAutopilotThread(config) as sim:
        assert sim.call(sim.sim.vehicle.accept_upload, items) == 0
        mavproxy = MavProxy(f"udpin:127.0.0.1:{port}", tmp_path)
        try:
            mavproxy.wait_for("online system 1")
            mavproxy.send("wp list")
            mavproxy.wait_for("Saved 3 waypoints")
            mavproxy.send("mode AUTO")
            mavproxy.wait_for("Reached waypoint #1")
            mavproxy.wait_for("Reached waypoint #2")
        finally:
            mavproxy.close()
    saved = (tmp_path / "way.txt").read_text().splitlines()
    assert saved[0].startswith("QGC WPL 110")
    latitudes_deg = [float(line.split("\t")[8]) for line in saved[1:]]
    assert latitudes_deg == pytest.approx([item.lat_deg for item in items], abs=1e-6)
