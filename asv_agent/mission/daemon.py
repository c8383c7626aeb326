"""The onboard decision loop: fix → cell → history → policy → waypoint → reached → sample.

The loop is the imperative shell around the pure `decision` module. It owns the vehicle only
while the vehicle is in AUTO because of it: when an operator takes it out of AUTO the loop
pauses, and it carries on when AUTO comes back. When every candidate waypoint is rejected, the
GPS is lost or jumps, or the disk is full, it holds the vehicle, raises an alert, and retries.

Every timing is monotonic. `time_scale` (> 1 only against a sped-up simulator) divides the
durations that depend on the boat's motion (leg timeout, GPS timeout, back-off); waiting for
an answer from the autopilot is not scaled.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import structlog

from asv_agent.autopilot.interface import (
    AutopilotLink,
    FlightMode,
    ReachSource,
    Telemetry,
    UploadResult,
)
from asv_agent.geodesy import distance_m
from asv_agent.lake.geofence import Geofence
from asv_agent.lake.scenario import Scenario
from asv_agent.mission.clock import MissionClock
from asv_agent.mission.config import DaemonConfig
from asv_agent.mission.decision import DecisionRecord, Waypoint, action_name, decide
from asv_agent.mission.log import MissionLog
from asv_agent.patrol.actions import transition_tables
from asv_agent.patrol.history import VisitHistory
from asv_agent.patrol.metrics import episode_metrics
from asv_agent.policy.base import Policy
from asv_agent.sensors.sources import SensorSource
from asv_agent.sensors.store import Sample, SampleStore, StoreFull

POLL_S = 0.05  # how often the loop looks at telemetry while the boat travels
WATCHDOG_SLICE_S = 1.0  # no wait in the loop goes longer than this without a tick
SAME_MOMENT_S = 0.005  # readings this close before "reached" came with it
MAX_SPEED_MPS = 5.0  # faster than any survey boat: a fix that moves faster has jumped
FIX_AGREES_WITHIN_S = 1.0  # a report of arrival waits this long for a fix in the cell
_log = structlog.get_logger("asv_agent.mission")


@dataclass
class MissionSummary:
    mission_id: str
    steps: int
    coverage: float
    t_eff: float
    avg_idleness: float
    worst_idleness: float
    rejections: int
    fallbacks: int
    samples: int
    alerts: int
    stop_reason: str
    wall_s: float
    trajectory: list[tuple[int, int]] = field(default_factory=list)


class MissionStopped(Exception):
    """Raised inside the loop when a stop was requested (SIGTERM, end of budget)."""


class MissionDaemon:
    def __init__(
        self,
        *,
        config: DaemonConfig,
        scenario: Scenario,
        policy: Policy,
        link: AutopilotLink,
        sensors: SensorSource | None,
        store: SampleStore,
        log: MissionLog,
        clock: MissionClock,
        mission_id: str,
        time_scale: float = 1.0,
        on_ready: Callable[[], None] | None = None,
        on_tick: Callable[[], None] | None = None,
    ) -> None:
        self.config = config
        self.mission = config.mission
        self.scenario = scenario
        self.policy = policy
        self.link = link
        self.sensors = sensors
        self.store = store
        self.log = log
        self.clock = clock
        self.mission_id = mission_id
        self.time_scale = time_scale
        self._on_ready = on_ready
        self._on_tick = on_tick or (lambda: None)
        grid = scenario.grid
        self.next_cell, self.legal = transition_tables(grid.visitable)
        self.geofence = Geofence.from_scenario(scenario, self.mission.geofence_margin_m)
        self.inside_fence = (self.geofence.cells_inside() & grid.visitable).ravel()
        self.history = VisitHistory(scenario, 1)
        self.trajectory: list[int] = []
        self.step = 0
        self.rejections = 0
        self.fallbacks = 0
        self.samples = 0
        self.alerts = 0
        self._commanded_mode: FlightMode | None = None
        self._last_mode = FlightMode.UNKNOWN
        self._last_good_fix: tuple[float, float, float] | None = None  # lat, lon, monotonic
        self._reached_at_s = 0.0  # monotonic time the last waypoint was reached
        self._stop = asyncio.Event()
        self._stop_reason = "completed"
        self._started = time.monotonic()
        self._structlog = _log.bind(mission_id=mission_id)

    # ----------------------------------------------------------------- the mission

    def request_stop(self, reason: str) -> None:
        """Ask the loop to end cleanly at the next safe point (SIGTERM, SIGINT)."""
        self._stop_reason = reason
        self._stop.set()

    async def run(self, resume_cells: list[int] | None = None) -> MissionSummary:
        """Fly the mission until its step budget, a stop request or a fatal error."""
        self._event(
            "start",
            mission_id=self.mission_id,
            scenario=self.scenario.name,
            scenario_hash=self.scenario.hash,
            policy=self.policy.name,
            model_card_sha256=getattr(self.policy, "card_sha256", None),
            steps_budget=self.mission.steps,
            resumed_from_step=len(resume_cells) - 1 if resume_cells else None,
            config=_config_record(self.config),
        )
        try:
            await self._wait_until_ready()
            if self._on_ready:
                self._on_ready()
            await self._begin(resume_cells)
            while not self._stop.is_set():
                if self.mission.end_action != "continue" and self.step >= self.mission.steps:
                    break
                await self._one_step()
            if not self._stop.is_set():
                await self._end_of_budget()
        except MissionStopped:
            pass
        finally:
            summary = self._summary()
            if self._stop_reason != "completed" and self._commanded_mode is FlightMode.AUTO:
                # A clean stop leaves the boat holding, not driving to a waypoint unattended.
                await self._command_mode(FlightMode.HOLD, why="daemon stopping")
            self._event(
                "stop",
                reason=self._stop_reason,
                steps=summary.steps,
                coverage=_finite_or_none(summary.coverage),
                t_eff=_finite_or_none(summary.t_eff),
                avg_idleness=_finite_or_none(summary.avg_idleness),
                rejections=self.rejections,
                fallbacks=self.fallbacks,
                samples=self.samples,
            )
        return summary

    async def _wait_until_ready(self) -> None:
        """Connected, armed and with a position fix: the first decision needs all three."""
        waits = (
            ("link", lambda t: t.connected, "waiting for the autopilot's heartbeat"),
            ("armed", lambda t: t.armed, "waiting for the vehicle to be armed"),
            ("fix", lambda t: t.has_position_fix, "waiting for a GPS fix"),
        )
        for name, ready, message in waits:
            if not ready(self.link.telemetry):
                self._alert(f"not_{name}", message)
                await self._wait_for(ready)

    async def _begin(self, resume_cells: list[int] | None) -> None:
        if resume_cells:
            # Event-sourced resume: the same visits give the same history.
            self.history.reset(np.array([resume_cells[0]]))
            for cell in resume_cells[1:]:
                self.history.apply(np.array([cell]))
            self.trajectory = list(resume_cells)
            self.step = len(resume_cells) - 1
            start = resume_cells[0]
        else:
            start = self._cell_of_fix(self.link.telemetry, fallback=None)
            self.history.reset(np.array([start]))
            self.trajectory = [start]
            self._visit_event(start, reached_by="start")
        # Planners that follow a cycle find their place on it from the current cell.
        self.policy.reset(self.scenario, np.array([start]), self.mission.policy_seed)
        if resume_cells:
            await self._recover_step_in_flight()

    async def _recover_step_in_flight(self) -> None:
        """After a crash the boat may have finished the leg it was on: if it now stands on a
        neighbour of the last visited cell, that leg counts as the step it was."""
        last = self.trajectory[-1]
        here = self._cell_of_fix(self.link.telemetry, fallback=last)
        moves = self.next_cell[last][self.legal[last]]
        if here != last and here in moves:
            action = int(np.flatnonzero((self.next_cell[last] == here) & self.legal[last])[0])
            row, col = self._row_col(here)
            lat, lon = self.scenario.grid.georef.cell_centre_latlon(row, col)
            self._event("in_flight_step", step=self.step, cell=[row, col])
            await self._arrive(Waypoint(action, here, row, col, float(lat), float(lon)))

    async def _one_step(self) -> None:
        self._on_tick()
        if not self.log.healthy:
            await self._wait_for_storage()
        telemetry = self.link.telemetry
        self._event("fix", step=self.step, **_fix_record(telemetry))
        record = decide(
            self.history,
            self.policy,
            self.next_cell,
            self.legal,
            self.inside_fence,
            self.scenario.grid,
        )
        self._event(
            "decision",
            step=self.step,
            cell=self._row_col(int(self.history.cell[0])),
            state_sha256=record.state_sha256,
            scores=record.scores,
            ranking=record.ranking,
            ranked_actions=[action_name(a) for a in record.ranking],
            candidates=[action_name(w.action) for w in record.candidates],
            dropped_by_geofence=[action_name(a) for a in record.dropped_by_fence],
        )
        chosen = await self._upload_best(record)
        if chosen is None:
            await self._hold_and_back_off(record)
            return
        waypoint, upload = chosen
        if not await self._travel(waypoint, upload):
            return  # the leg was given up (timeout, rejected re-upload): decide again
        await self._arrive(waypoint)

    async def _upload_best(self, record: DecisionRecord) -> tuple[Waypoint, UploadResult] | None:
        """Upload the best candidate; on a rejection, fall back to the next one."""
        for rank, waypoint in enumerate(record.candidates):
            result = await self._upload(waypoint)
            if result.accepted:
                self._retry_s = self.mission.retry_initial_s
                return waypoint, result
            self.rejections += 1
            self._event(
                "rejection",
                step=self.step,
                action=action_name(waypoint.action),
                rank=rank,
                reason=result.reason,
                stage=result.stage,
            )
            if rank + 1 < len(record.candidates):
                self.fallbacks += 1
                following = record.candidates[rank + 1]
                self._event(
                    "fallback",
                    step=self.step,
                    rejected=action_name(waypoint.action),
                    next=action_name(following.action),
                    next_rank=rank + 1,
                )
        return None

    async def _upload(self, waypoint: Waypoint) -> UploadResult:
        """Upload `waypoint` (logged) and run it. An upload that failed because the link went
        down under it is no refusal: the same one is sent again once the link is back."""
        while True:
            if self._stop.is_set():
                raise MissionStopped
            await self._wait_for_link()  # nothing is sent into a link known to be down
            self._on_tick()
            result = await self.link.upload_waypoint(
                waypoint.lat_deg,
                waypoint.lon_deg,
                loiter_s=self.mission.loiter_s,
                acceptance_radius_m=self.mission.acceptance_radius_m,
                timeout_s=self.config.autopilot.command_timeout_s,
            )
            self._event(
                "upload",
                step=self.step,
                action=action_name(waypoint.action),
                target=[waypoint.row, waypoint.col],
                lat_deg=waypoint.lat_deg,
                lon_deg=waypoint.lon_deg,
                accepted=result.accepted,
                reason=result.reason,
                final_seq=result.final_seq,
            )
            if result.accepted or self.link.telemetry.connected:
                break
        if result.accepted:
            await self._engage_auto()
        return result

    async def _engage_auto(self) -> None:
        """Run the uploaded waypoint: AUTO, unless an operator has the vehicle."""
        mode = self.link.telemetry.flight_mode
        if mode is FlightMode.AUTO:
            self._commanded_mode = FlightMode.AUTO
            return
        if self._operator_has_vehicle(self.link.telemetry):
            return
        await self._command_mode(FlightMode.AUTO, why="waypoint uploaded")

    async def _hold_and_back_off(self, record: DecisionRecord) -> None:
        """Every candidate was rejected: hold, alert, and try again after a growing pause."""
        retry_s = getattr(self, "_retry_s", self.mission.retry_initial_s)
        await self._alert_and_hold(
            "all_rejected",
            f"all {len(record.candidates)} waypoints rejected; holding, retry in {retry_s:g} s",
            why="all waypoints rejected",
        )
        self._retry_s = await self._back_off(retry_s)

    async def _travel(self, waypoint: Waypoint, upload: UploadResult) -> bool:
        """Wait until the waypoint is reached, handling whatever happens on the way.

        The last good fix is kept from the leg before (the arrival's): a jump at the very start
        of a leg is then a jump too, not the first fix of the leg."""
        while True:
            leg_s = self._scaled(self.mission.leg_timeout_s)
            reach = asyncio.create_task(self._wait_reached(upload.final_seq, leg_s))
            try:
                interrupted = await self._watch_leg(reach, upload)
            finally:
                reach.cancel()
            if not interrupted:
                reached = reach.result()
                if reached is None:
                    self._alert(
                        "leg_timeout", "the waypoint was not reached in time; deciding again"
                    )
                    return False
                if await self._fix_in_cell(waypoint):
                    if reached.source is ReachSource.DISTANCE and self.mission.loiter_s > 0:
                        # Our GPS fallback fires on arrival; the vehicle's loiter still runs.
                        await self._sleep(self._scaled(self.mission.loiter_s, floor_s=0.0))
                        self._reached_at_s = time.monotonic()
                    self._event(
                        "reached",
                        step=self.step,
                        target=[waypoint.row, waypoint.col],
                        source=reached.source.value,
                        distance_m=reached.distance_m,
                    )
                    return True
                # The autopilot says it got there, our own fix does not: the GPS went (handled
                # as such), or it puts the boat in another cell (an offset that outlasted the
                # jump check, a spoofed report). That word alone makes no visit: send the leg
                # again, after a pause against a busy loop.
                if not await self._handle_interruption(self.link.telemetry, upload):
                    self._alert(
                        "reach_disputed",
                        "the autopilot reports the waypoint reached, the GPS fix is in another "
                        "cell; sending the leg again",
                    )
                    await self._sleep(self._scaled(self.mission.retry_initial_s, floor_s=0.05))
            result = await self._upload(waypoint)  # the same leg again, from where it stands
            if not result.accepted:
                self.rejections += 1
                self._event(
                    "rejection",
                    step=self.step,
                    action=action_name(waypoint.action),
                    rank=0,
                    reason=result.reason,
                    stage=result.stage,
                )
                return False
            upload = result

    async def _wait_for_link(self) -> None:
        """Return at once while the autopilot is heard; else alert and wait for its heartbeat."""
        if self.link.telemetry.connected:
            return
        self._alert("link_lost", "no heartbeat from the autopilot; waiting")
        await self._wait_for(lambda t: t.connected)
        self._event("link_restored", step=self.step)

    async def _fix_in_cell(self, waypoint: Waypoint) -> bool:
        """Whether our GPS fix puts the boat in the waypoint's cell, waiting a moment for it:
        a position report can come just after the report of arrival."""
        georef = self.scenario.grid.georef

        def inside(t: Telemetry) -> bool:
            if t.lat_deg is None or t.lon_deg is None:
                return False
            row, col = georef.cell_of_latlon(t.lat_deg, t.lon_deg)
            return (int(row), int(col)) == (waypoint.row, waypoint.col)

        return await self.link.wait_telemetry(inside, FIX_AGREES_WITHIN_S) is not None

    async def _wait_reached(self, seq: int | None, timeout_s: float):
        event = await self.link.wait_reached(
            seq, timeout_s, fallback_distance_m=self.mission.reached_distance_m
        )
        # Stamped here, as the link reports it: sensor readings from then on belong to the
        # waypoint.
        self._reached_at_s = time.monotonic()
        return event

    async def _watch_leg(self, reach: asyncio.Task, upload: UploadResult) -> bool:
        """Watch telemetry until `reach` ends; True if an interruption needs a new upload."""
        while True:
            done, _ = await asyncio.wait({reach}, timeout=POLL_S)
            if self._stop.is_set():
                raise MissionStopped
            self._on_tick()
            telemetry = self.link.telemetry
            self._note_mode(telemetry)
            # An arrival is judged on a current, trusted fix; without one, the GPS first.
            if done and self._gps_ok(telemetry) and self._position_trusted(telemetry):
                return False
            if await self._handle_interruption(telemetry, upload):
                return True

    async def _handle_interruption(self, telemetry: Telemetry, upload: UploadResult) -> bool:
        """Wait out a link loss, GPS loss or jump, or an operator; True if the leg must be
        uploaded again."""
        if not telemetry.connected:
            await self._wait_for_link()
            self._last_good_fix = None  # the boat may have moved while we could not see it
            return True
        if not telemetry.armed:
            # A reboot or a person disarmed the vehicle, and arming it is a person's decision.
            # Arming is the signal to go, as at the start: the mode the vehicle is in now may
            # be its boot mode, not an operator's choice, so the daemon forgets the mode it
            # had commanded and takes the boat again once it is armed.
            self._alert("disarmed", "the vehicle is disarmed; waiting for it to be armed")
            await self._wait_for(lambda t: t.armed and t.connected)
            self._commanded_mode = None
            self._last_good_fix = None
            self._event("armed", step=self.step, mode=self.link.telemetry.flight_mode.value)
            return True
        if self._operator_has_vehicle(telemetry):
            self._event("pause", step=self.step, mode=telemetry.flight_mode.value)
            await self._wait_for(lambda t: t.flight_mode is FlightMode.AUTO and t.connected)
            self._commanded_mode = FlightMode.AUTO
            self._last_good_fix = None  # the operator may have driven the boat anywhere
            self._note_mode(self.link.telemetry)
            self._event("resume", step=self.step)
            return True
        if not self._gps_ok(telemetry):
            # Fixes also stop when the whole link does, which it reports only later.
            self._alert("gps_lost", "no GPS fix; holding until it comes back")
            await self._command_mode(FlightMode.HOLD, why="GPS lost")
            fixed = await self._wait_for(lambda t: self._gps_ok(t) or not t.connected)
            if self._gps_ok(fixed):
                self._event("gps_restored", step=self.step, **_fix_record(fixed))
            return True
        if not self._position_trusted(telemetry):
            self._alert("gps_jump", "the position jumped; holding until it settles")
            await self._command_mode(FlightMode.HOLD, why="GPS jump")
            await self._wait_for_settled_position()
            self._event("gps_restored", step=self.step, **_fix_record(self.link.telemetry))
            return True
        if telemetry.mission_total is not None and telemetry.mission_total < upload.item_count:
            # The autopilot lost the mission (a reboot clears it): upload the leg again.
            self._alert("mission_lost", "the autopilot no longer has the waypoint; uploading again")
            return True
        return False

    async def _arrive(self, waypoint: Waypoint) -> None:
        """The waypoint is reached: sample and commit, then record the visit, then decide.

        Samples are durable before the visit is on record. A crash in between leaves samples
        of a step that the resumed daemon completes again, and the store's primary key keeps
        the first ones: nothing is lost and nothing is duplicated.
        """
        cell = self._cell_of_fix(self.link.telemetry, fallback=waypoint.cell)
        await self._sample(cell, self.step + 1)
        self.step += 1
        self.history.apply(np.array([cell]))
        self.trajectory.append(cell)
        self._visit_event(cell, reached_by=action_name(waypoint.action), target=waypoint.cell)

    async def _sample(self, cell: int, step: int) -> None:
        if self.sensors is None:
            return
        since_s = self._reached_at_s - SAME_MOMENT_S
        values = await self.sensors.read(self.config.sensors.timeout_s, since_s)
        missing = [name for name in self.sensors.names if name not in values]
        telemetry = self.link.telemetry
        stamp = self.clock.stamp()
        row, col = self._row_col(cell)
        samples = [
            Sample(
                mission_id=self.mission_id,
                step=step,
                sensor=name,
                value=value,
                lat_deg=telemetry.lat_deg,
                lon_deg=telemetry.lon_deg,
                row=row,
                col=col,
                time_unix_s=stamp.unix_s,
                time_source=stamp.source,
                mono_s=stamp.monotonic_s,
            )
            for name, value in values.items()
        ]
        retry_s = None
        while True:
            try:
                added = self.store.add(samples)
                break
            except StoreFull as error:
                # Keep the samples in memory and the boat still until the store takes them:
                # one alert and one hold, then retries with a growing pause.
                if retry_s is None:
                    await self._alert_and_hold(
                        "store_full",
                        f"cannot write samples ({error}); holding",
                        why="data store full",
                    )
                    retry_s = self.mission.retry_initial_s
                retry_s = await self._back_off(retry_s)
        if retry_s is not None:
            self._event("storage_restored", step=self.step)
        self.samples += added
        self._event(
            "sample",
            step=step,
            cell=[row, col],
            values=values,
            missing=missing,
            new_rows=added,
            lat_deg=telemetry.lat_deg,
            lon_deg=telemetry.lon_deg,
        )

    async def _wait_for_storage(self) -> None:
        """The mission log cannot be written (disk full): hold, and retry until it can. The
        events wait in memory meanwhile; the journal still gets every one of them."""
        await self._alert_and_hold(
            "log_unwritable",
            f"cannot write the mission log ({self.log.last_error})",
            why="mission log cannot be written",
        )
        retry_s = self.mission.retry_initial_s
        while not self.log.flush():
            retry_s = await self._back_off(retry_s)
        self._event("storage_restored", step=self.step)

    async def _end_of_budget(self) -> None:
        action = self.mission.end_action
        self._event("budget_done", steps=self.step, end_action=action)
        if self._operator_has_vehicle(self.link.telemetry):
            return
        if action == "hold":
            await self._command_mode(FlightMode.HOLD, why="step budget done")
        elif action == "rtl":
            await self._command_mode(FlightMode.RTL, why="step budget done")

    # ----------------------------------------------------------------- helpers

    def _operator_has_vehicle(self, telemetry: Telemetry) -> bool:
        """Someone else moved the vehicle out of the mode we put it in."""
        mode = telemetry.flight_mode
        return (
            self._commanded_mode is not None
            and mode is not FlightMode.UNKNOWN
            and mode is not self._commanded_mode
            and telemetry.connected
        )

    async def _command_mode(self, mode: FlightMode, why: str) -> bool:
        if self.link.telemetry.flight_mode is mode:
            self._commanded_mode = mode
            self._event("mode_command", mode=mode.value, accepted=True, reason="ALREADY", why=why)
            return True
        result = await self.link.set_mode(mode, timeout_s=self.config.autopilot.command_timeout_s)
        if result.accepted:
            self._commanded_mode = mode
            # Wait for the heartbeat to show it, so that the old mode is not taken for an
            # operator's doing.
            await self.link.wait_telemetry(
                lambda t: t.flight_mode is mode, self.config.autopilot.command_timeout_s
            )
        self._event(
            "mode_command", mode=mode.value, accepted=result.accepted, reason=result.reason, why=why
        )
        self._note_mode(self.link.telemetry)
        return result.accepted

    def _note_mode(self, telemetry: Telemetry) -> None:
        mode = telemetry.flight_mode
        if mode is not self._last_mode and mode is not FlightMode.UNKNOWN:
            by = "agent" if mode is self._commanded_mode else "operator"
            self._event(
                "mode_change",
                step=self.step,
                mode=mode.value,
                previous=self._last_mode.value,
                by=by,
                raw=telemetry.flight_mode_raw,
            )
            self._last_mode = mode

    def _gps_ok(self, telemetry: Telemetry) -> bool:
        if not telemetry.has_position_fix or telemetry.position_monotonic_s is None:
            return False
        age_s = time.monotonic() - telemetry.position_monotonic_s
        return age_s <= self._scaled(self.mission.gps_timeout_s)

    def _position_trusted(self, telemetry: Telemetry) -> bool:
        """False when the fix jumped further than the boat can have moved since the last one."""
        if telemetry.lat_deg is None:
            return False
        now = time.monotonic()
        last = self._last_good_fix
        if last is not None:
            jump_m = distance_m(last[0], last[1], telemetry.lat_deg, telemetry.lon_deg)
            limit_m = (
                self.mission.max_jump_cells * self.scenario.grid.georef.cell_size_m
                + MAX_SPEED_MPS * (now - last[2]) * self.time_scale
            )
            if jump_m > limit_m:
                return False
        self._last_good_fix = (telemetry.lat_deg, telemetry.lon_deg, now)
        return True

    async def _wait_for_settled_position(self) -> None:
        """After a jump: accept the position once it returns near the last good one, or once
        it has stayed consistent for the GPS timeout (the jump was the old fix's error)."""
        settle_s = self._scaled(self.mission.gps_timeout_s, floor_s=0.2)
        anchor = self.link.telemetry
        anchor_time = time.monotonic()
        while True:
            await self._sleep(POLL_S)
            t = self.link.telemetry
            if t.lat_deg is None or not t.has_position_fix:
                continue
            if self._position_trusted(t):
                return
            drift_m = distance_m(anchor.lat_deg, anchor.lon_deg, t.lat_deg, t.lon_deg)
            if drift_m > self.scenario.grid.georef.cell_size_m:
                anchor, anchor_time = t, time.monotonic()
            elif time.monotonic() - anchor_time >= settle_s:
                self._last_good_fix = (t.lat_deg, t.lon_deg, time.monotonic())
                return

    def _cell_of_fix(self, telemetry: Telemetry, fallback: int | None) -> int:
        """The visitable cell of a fix; a fix on land or off the grid maps to the nearest
        visitable cell (or to `fallback`, the cell the boat was sent to)."""
        grid = self.scenario.grid
        row, col = grid.georef.cell_of_latlon(telemetry.lat_deg, telemetry.lon_deg)
        row, col = int(row), int(col)
        if grid.is_visitable(row, col):
            return row * grid.shape[1] + col
        if fallback is not None:
            return fallback
        rows, cols = np.nonzero(grid.visitable)
        nearest = int(np.argmin((rows - row) ** 2 + (cols - col) ** 2))
        return int(rows[nearest] * grid.shape[1] + cols[nearest])

    def _scaled(self, boat_s: float, floor_s: float = 1.0) -> float:
        """A duration of the boat's world in wall seconds; never below `floor_s`, because the
        link's own latencies do not shrink with a simulator's speed-up."""
        return max(boat_s / self.time_scale, floor_s) if self.time_scale != 1.0 else boat_s

    async def _wait_for(self, predicate: Callable[[Telemetry], bool]) -> Telemetry:
        while True:
            if self._stop.is_set():
                raise MissionStopped
            self._on_tick()
            telemetry = await self.link.wait_telemetry(predicate, 0.5)
            if telemetry is not None:
                return telemetry

    async def _sleep(self, seconds: float) -> None:
        """Wait, in slices of at most a second that each tick the watchdog; a stop ends it."""
        deadline = time.monotonic() + max(seconds, 0.0)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            try:
                await asyncio.wait_for(self._stop.wait(), min(remaining, WATCHDOG_SLICE_S))
            except TimeoutError:
                self._on_tick()
                continue
            raise MissionStopped

    def _alert(self, kind: str, message: str) -> None:
        self.alerts += 1
        self._event("alert", step=self.step, kind=kind, message=message, level="warning")

    async def _alert_and_hold(self, kind: str, message: str, why: str) -> None:
        """Alert, then hold the boat, unless an operator has it."""
        self._alert(kind, message)
        if not self._operator_has_vehicle(self.link.telemetry):
            await self._command_mode(FlightMode.HOLD, why=why)

    async def _back_off(self, retry_s: float) -> float:
        """Pause `retry_s` (scaled, at least 0.05 s); return the pause for the next try, twice
        as long up to `retry_max_s`."""
        await self._sleep(self._scaled(retry_s, floor_s=0.05))
        return min(retry_s * 2, self.mission.retry_max_s)

    def _visit_event(self, cell: int, reached_by: str, target: int | None = None) -> None:
        self._event(
            "visit",
            step=self.step,
            cell=self._row_col(cell),
            target=None if target is None else self._row_col(target),
            by=reached_by,
        )

    def _event(self, event: str, **fields) -> None:
        """One event: into the mission log (durable), and to the structured log (journald)."""
        record = self.log.write(event, **fields)
        level = "warning" if event in ("alert", "rejection") else "info"
        details = {key: value for key, value in record.items() if key != "event"}
        getattr(self._structlog, level)(f"mission.{event}", **details)

    def _row_col(self, cell: int) -> list[int]:
        return list(divmod(int(cell), self.scenario.grid.shape[1]))

    def _summary(self) -> MissionSummary:
        trajectory = np.array([self.trajectory]) if self.trajectory else None
        if trajectory is not None and trajectory.shape[1] > 1:
            metrics = episode_metrics(self.scenario, trajectory)
            values = {
                "coverage": float(metrics.coverage[0]),
                "t_eff": float(metrics.t_eff[0]),
                "avg_idleness": float(metrics.avg_idleness[0]),
                "worst_idleness": float(metrics.worst_idleness[0]),
            }
        else:
            values = dict.fromkeys(
                ("coverage", "t_eff", "avg_idleness", "worst_idleness"), math.nan
            )
        n_cols = self.scenario.grid.shape[1]
        return MissionSummary(
            mission_id=self.mission_id,
            steps=self.step,
            rejections=self.rejections,
            fallbacks=self.fallbacks,
            samples=self.samples,
            alerts=self.alerts,
            stop_reason=self._stop_reason,
            wall_s=time.monotonic() - self._started,
            trajectory=[divmod(c, n_cols) for c in self.trajectory],
            **values,
        )


def _finite_or_none(value: float) -> float | None:
    """JSON has no NaN: a metric that does not exist yet (no step flown) is null."""
    return value if math.isfinite(value) else None


def _fix_record(t: Telemetry) -> dict:
    return {
        "lat_deg": t.lat_deg,
        "lon_deg": t.lon_deg,
        "fix_type": int(t.fix_type),
        "satellites": t.satellites,
        "hdop": t.hdop,
        "mode": t.flight_mode.value,
        "battery_pct": t.battery_remaining_pct,
    }


def _config_record(config: DaemonConfig) -> dict:
    from dataclasses import asdict

    record = asdict(config)
    record["data_dir"] = str(config.data_dir)
    return record
