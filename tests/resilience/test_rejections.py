"""Storms of refusals: the autopilot DENIES most uploads, or stops answering some of them.

Each refused candidate falls back to the next best; when all are refused the daemon holds,
alerts and tries again after a growing pause. An upload that times out is a refusal with
reason TIMEOUT. Either way the mission flies its budget."""

import itertools
import re

from asv_agent.sim.faults import FaultConfig
from tests.mission.harness import flying
from tests.resilience.checks import assert_resilient

SEED = 11
RETRY = re.compile(r"retry in ([0-9.]+) s")


async def test_storm_of_denied_uploads_falls_back_holds_and_completes(tmp_path):
    steps = 8
    faults = FaultConfig(rejection_probability=0.9, seed=SEED)
    async with flying(tmp_path, steps=steps, faults=faults) as flight:
        summary = await flight.result()
    events = flight.events()
    assert_resilient(flight.data_dir, events, flight.sim.sim, steps)
    rejections = [e for e in events if e["event"] == "rejection"]
    assert rejections and {e["reason"] for e in rejections} == {"DENIED"}
    assert summary.fallbacks > 0
    alerts = [e for e in events if e["event"] == "alert" and e["kind"] == "all_rejected"]
    assert alerts, "at 0.9 most decisions have every candidate refused"
    holds = [e for e in events if e["event"] == "mode_command" and e["mode"] == "HOLD"]
    assert "all waypoints rejected" in {e["why"] for e in holds}
    # While the refusals go on, each pause is twice the last (up to retry_max_s).
    pauses_s = [
        float(RETRY.search(e["message"])[1]) for e in alerts if e["step"] == alerts[0]["step"]
    ]
    retry_max_s = events[0]["config"]["mission"]["retry_max_s"]
    assert all(b == min(2 * a, retry_max_s) for a, b in itertools.pairwise(pauses_s))


async def test_upload_timeouts_are_refusals_that_fall_back_and_the_mission_completes(tmp_path):
    steps = 6
    faults = FaultConfig(upload_timeout_probability=0.3, seed=SEED)
    # A short command timeout keeps the test short; MAVSDK gives up on its own at ~2.5 s.
    async with flying(
        tmp_path, steps=steps, faults=faults, autopilot_changes={"command_timeout_s": 1.0}
    ) as flight:
        await flight.result()
    events = flight.events()
    assert_resilient(flight.data_dir, events, flight.sim.sim, steps)
    timeouts = [e for e in events if e["event"] == "rejection" and e["reason"] == "TIMEOUT"]
    assert timeouts and flight.sim.sim.uploads_stalled >= len(timeouts)
    after_timeout = [events[events.index(e) + 1]["event"] for e in timeouts]
    assert set(after_timeout) <= {"fallback", "alert"}  # the next candidate, or a hold
