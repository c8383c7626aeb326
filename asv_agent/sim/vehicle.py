"""The simulated vehicle: modes, commands, mission, physics, battery and faults. No I/O.

`Vehicle` takes decoded MAVLink messages and elapsed time, and returns the messages the vehicle
sends in answer. The I/O shell (`autopilot.SimulatedAutopilot`) moves bytes and keeps time. Every
public method returns the messages to send, in order.

Behaviour, where autopilots differ (see docs/simulator.md):
- ArduPilot keeps home in mission slot 0 and starts a mission at item 1; PX4 starts at item 0.
- A new mission restarts from its first item, and if the vehicle is in AUTO it follows it at
  once (PX4's behaviour; ArduPilot keeps its index, a simplification here).
- At the end of a mission the vehicle stays in AUTO and keeps station at the last waypoint (an
  ArduPilot boat with MIS_DONE_BEHAVE = Loiter).
- The motors run only when armed, in AUTO, GUIDED or RTL (or PX4's Hold after a reposition),
  with battery left. HOLD and MANUAL (no RC in a simulator) idle the motors: the boat drifts.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from asv_agent.sim import telemetry
from asv_agent.sim.config import SimConfig
from asv_agent.sim.faults import GpsJump, OperatorModeChange, Window
from asv_agent.sim.geo import LocalFrame, distance_m
from asv_agent.sim.kinematics import BoatState, step
from asv_agent.sim.mission import MissionItem, MissionRunner, home_item
from asv_agent.sim.mission_protocol import MissionProtocol
from asv_agent.sim.modes import Flavour, Mode, decode_custom_mode, decode_px4_mode
from asv_agent.sim.water_field import WaterField

MISSION_MESSAGES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_CLEAR_ALL",
        "MISSION_ACK",
    }
)
FORCE_ARM_MAGIC = 21196  # COMPONENT_ARM_DISARM param2 that skips the arming checks
STATION_KEEPING_M = 2.0  # dead band around a held point: the motors idle inside it
INSTRUCTIONS_KEPT = 100_000  # the record of what the vehicle was told keeps the latest
MAX_SPEED_MPS = 50.0  # no hull goes faster, and GLOBAL_POSITION_INT's cm/s fit in an int16


@dataclass(frozen=True)
class Instruction:
    """One thing the vehicle was told, and its answer, like a line of an autopilot's log.

    `kind` is "command" (COMMAND_LONG/INT with param1…param4; the SET_MODE message as
    MAV_CMD_DO_SET_MODE with base and custom mode, MISSION_SET_CURRENT as
    MAV_CMD_DO_SET_MISSION_CURRENT with the seq) or "mission" (a complete upload, `items` as
    received; a clear has none). `result` is a MAV_RESULT or a MAV_MISSION_RESULT.
    """

    wall_s: float  # the simulator's wall clock: seconds since it started
    kind: str
    command: int  # the MAV_CMD of a command; 0 for a mission
    result: int
    params: tuple[float, ...] = ()
    items: tuple[MissionItem, ...] = ()


class Vehicle:
    """One simulated surface boat with its autopilot."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.flavour = config.autopilot
        self.frame = LocalFrame(config.home_lat_deg, config.home_lon_deg)
        self.boat = BoatState()
        self.home_local = (0.0, 0.0)
        self.mode = config.boot_mode
        self.armed = config.start_armed
        self.items: tuple[MissionItem, ...] = ()
        self.runner: MissionRunner | None = None
        self.hold_point: tuple[float, float] = (0.0, 0.0)  # where GUIDED/AUTO keep station
        self.guided_target: tuple[float, float] | None = None
        self.guided_speed_mps: float | None = None
        self.speed_override_mps: float | None = None  # DO_CHANGE_SPEED / CRUISE_SPEED
        self.acceptance_radius_m = config.acceptance_radius_m
        self.sim_time_s = 0.0  # since the simulator started
        self.boot_sim_s = 0.0  # sim time of the last boot
        self.boot_count = 0
        self.battery_used_ah = 0.0
        self.uploads_accepted = 0
        self.uploads_rejected = 0
        self.reached: list[tuple[int, float]] = []  # (seq, sim time) of every reached item
        self.instructions: deque[Instruction] = deque(maxlen=INSTRUCTIONS_KEPT)
        self.stream_intervals_s: dict[int, float | None] = dict(telemetry.DEFAULT_INTERVALS_S)
        self.stream_intervals_s[mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT] = (
            config.sensor_interval_wall_s
        )
        self.params = telemetry.default_params(self)
        self.protocol = MissionProtocol(self)
        self.water = WaterField(
            seed=config.seed,
            scenario=config.scenario,
            reference_deg=(config.home_lat_deg, config.home_lon_deg),
        )
        faults = config.faults
        fault_seed = config.seed if faults.seed is None else faults.seed
        self._fault_rng = random.Random(f"faults-{fault_seed}")
        self._sensor_rng = random.Random(f"sensors-{config.seed}")
        self._rejected_cells = frozenset(faults.rejected_cells)
        self._reboots = sorted(faults.reboots_at_s)
        self._operator_modes = sorted(faults.operator_modes, key=lambda m: m.at_s)
        self._link_drops: list[Window] = list(faults.link_drops)
        self._gps_losses: list[Window] = list(faults.gps_loss)
        self._gps_jumps: list[GpsJump] = list(faults.gps_jumps)
        self._silent_until_s = -math.inf  # on the faults' clock: rebooting until then
        self._wall_s = 0.0
        self._gps_fix: tuple[int, tuple[float, float]] | None = None
        self._outbox: list = []
        self._reboot_requested = False

    # --- time ----------------------------------------------------------------------------

    @property
    def fault_time_s(self) -> float:
        """Now, on the clock that the fault plan's times use."""
        return self.sim_time_s if self.config.faults.clock == "sim" else self._wall_s

    @property
    def boot_time_s(self) -> float:
        return self.sim_time_s - self.boot_sim_s

    @property
    def time_boot_ms(self) -> int:
        return int(self.boot_time_s * 1000) % 2**32

    @property
    def rebooting(self) -> bool:
        return self.fault_time_s < self._silent_until_s

    @property
    def link_up(self) -> bool:
        """Whether the vehicle can send and receive now (no link drop, not rebooting)."""
        t = self.fault_time_s
        return not self.rebooting and not any(w.contains(t) for w in self._link_drops)

    def advance(self, dt_s: float, wall_s: float) -> list:
        """Advance the simulation by dt_s simulation seconds; wall_s is the wall clock since
        start. Integrates in steps of at most physics_step_s, so any speed-up is accurate."""
        self._wall_s = wall_s
        n_steps = max(1, math.ceil(dt_s / self.config.physics_step_s - 1e-9))
        h = dt_s / n_steps
        if self._reboot_requested:
            self._reboot_requested = False
            self.reboot()
        for _ in range(n_steps):
            self.sim_time_s += h
            self._apply_scheduled_faults()
            target, speed = self._steering()
            drive = target is not None and self.armed and self.battery_remaining > 0
            speed_mps = min(speed or self._speed, MAX_SPEED_MPS)  # whatever it was told
            self.boat = step(self.boat, target if drive else None, h, self.config.boat, speed_mps)
            self._drain_battery(h)
        return self._take_outbox()

    def poll(self, wall_s: float) -> list:
        """Protocol timers (mission re-requests) on the wall clock."""
        self._wall_s = wall_s
        for msg in self.protocol.poll(wall_s):
            self._emit(msg)
        return self._take_outbox()

    # --- what the outside sees ------------------------------------------------------------

    @property
    def position_deg(self) -> tuple[float, float]:
        """The true (lat, lon) of the boat."""
        return self.frame.to_geodetic(*self.boat.position)

    @property
    def home_deg(self) -> tuple[float, float]:
        return self.frame.to_geodetic(*self.home_local)

    @property
    def gps_lost(self) -> bool:
        t = self.fault_time_s
        return any(w.contains(t) for w in self._gps_losses)

    def reported_position_deg(self) -> tuple[float, float] | None:
        """The (lat, lon) the GPS reports: noise drawn once per fix, jumps added; None if lost."""
        if self.gps_lost:
            return None
        east, north = self.boat.position
        noise_e, noise_n = self._gps_noise()
        t = self.fault_time_s
        jump_e = sum(j.east_m for j in self._gps_jumps if j.contains(t))
        jump_n = sum(j.north_m for j in self._gps_jumps if j.contains(t))
        return self.frame.to_geodetic(east + noise_e + jump_e, north + noise_n + jump_n)

    def _gps_noise(self) -> tuple[float, float]:
        sigma = self.config.gps_noise_m
        if sigma <= 0:
            return 0.0, 0.0
        fix = int(self.sim_time_s / self.config.gps_fix_interval_s)
        if self._gps_fix is None or self._gps_fix[0] != fix:
            rng = random.Random(f"gps-{self.config.seed}-{fix}")
            self._gps_fix = (fix, (rng.gauss(0.0, sigma), rng.gauss(0.0, sigma)))
        return self._gps_fix[1]

    @property
    def battery_remaining(self) -> float:
        """Charge left, 0…1."""
        return max(0.0, 1.0 - self.battery_used_ah / self.config.battery_capacity_ah)

    @property
    def battery_current_a(self) -> float:
        c = self.config
        load = min(1.0, (self.boat.speed_mps / c.boat.cruise_speed_mps) ** 2)
        return c.current_idle_a + (c.current_cruise_a - c.current_idle_a) * load

    @property
    def battery_voltage_v(self) -> float:
        # A LiPo from 3.3 V (empty) to 4.2 V (full) per cell, linear: crude but monotonic.
        return self.config.battery_cells * (3.3 + 0.9 * self.battery_remaining)

    @property
    def first_mission_seq(self) -> int:
        return 1 if self.flavour.home_is_item_0 else 0

    @property
    def current_seq(self) -> int:
        return self.runner.current if self.runner is not None else 0

    def mission_state(self) -> int:
        """MISSION_STATE of MISSION_CURRENT."""
        if self.runner is None or len(self.items) <= self.first_mission_seq:
            return mavlink.MISSION_STATE_NO_MISSION
        if self.runner.finished:
            return mavlink.MISSION_STATE_COMPLETE
        if self.mode is Mode.AUTO:
            return mavlink.MISSION_STATE_ACTIVE
        started = any(seq >= self.first_mission_seq for seq, _ in self.reached)
        return mavlink.MISSION_STATE_PAUSED if started else mavlink.MISSION_STATE_NOT_STARTED

    def sensor_sample(self):
        """A water-quality reading at the boat's true position."""
        return self.water.measure(*self.position_deg, self._sensor_rng)

    def stream(self, msg_id: int) -> list:
        """The message(s) of one telemetry stream (also for REQUEST_MESSAGE); [] if unknown."""
        return telemetry.build(self, msg_id)

    # --- operator and test hooks ---------------------------------------------------------

    def set_mode_as_operator(self, mode: Mode) -> list:
        """Switch mode as a pilot with a transmitter would: no checks, no command ack."""
        self._enter_mode(mode, checked=False)
        return self._take_outbox()

    def set_armed_as_operator(self, armed: bool) -> list:
        """Arm or disarm as a pilot would with the transmitter's switch (the arming checks
        apply, as they do to a pilot)."""
        self._arm(armed, force=False)
        return self._take_outbox()

    def reboot(self) -> list:
        """Restart the autopilot: mission cleared, disarmed, boot mode, boot time reset, and
        silent for reboot_duration_s."""
        self.items = ()
        self.runner = None
        self.armed = False
        self.guided_target = None
        self.speed_override_mps = None
        self.mode = self.config.boot_mode
        self.hold_point = self.boat.position
        self.boot_sim_s = self.sim_time_s
        self.boot_count += 1
        self.protocol.reset()
        self._silent_until_s = self.fault_time_s + self.config.reboot_duration_s
        self._outbox.clear()
        return []

    def drop_link(self, duration_s: float) -> None:
        """Lose the link from now for duration_s on the faults' clock."""
        self._link_drops.append(Window(self.fault_time_s, duration_s))

    def lose_gps(self, duration_s: float) -> None:
        """No fix and no position from now for duration_s on the faults' clock."""
        self._gps_losses.append(Window(self.fault_time_s, duration_s))

    def inject_gps_jump(self, east_m: float, north_m: float, duration_s: float) -> None:
        """Offset the reported position from now for duration_s on the faults' clock."""
        self._gps_jumps.append(GpsJump(self.fault_time_s, east_m, north_m, duration_s))

    # --- incoming messages ---------------------------------------------------------------

    def handle(self, msg, wall_s: float) -> list:
        """React to one message from a ground station or companion computer."""
        self._wall_s = wall_s
        if not self._addressed_to_us(msg):
            return []
        kind = msg.get_type()
        if kind in MISSION_MESSAGES:
            for out in self.protocol.handle(msg, wall_s):
                self._emit(out)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(msg)
        elif kind == "SET_MODE":
            result = self._set_mode_from_base_custom(int(msg.base_mode), int(msg.custom_mode), 0)
            mode = (float(msg.base_mode), float(msg.custom_mode))
            self._note_command(mavlink.MAV_CMD_DO_SET_MODE, result, mode)
            self._emit(self._command_ack(msg, mavlink.MAVLINK_MSG_ID_SET_MODE, result))
        elif kind == "MISSION_SET_CURRENT":
            accepted = mavlink.MAV_RESULT_ACCEPTED
            self._note_command(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, accepted, (float(msg.seq),))
            self._set_current(int(msg.seq))
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT))
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self._on_position_target(msg)
        elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            self._on_param(msg)
        elif kind == "REQUEST_DATA_STREAM":
            pass  # legacy stream request: the simulator streams everything anyway
        return self._take_outbox()

    def _addressed_to_us(self, msg) -> bool:
        system = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        return system in (0, self.config.system_id) and component in (0, self.config.component_id)

    # --- commands ------------------------------------------------------------------------

    def _on_command(self, msg) -> None:
        command = int(msg.command)
        # NaN means "unset" in MAVLink command parameters (MAVSDK sends it): read it as 0.
        p = [float(getattr(msg, f"param{i}")) for i in range(1, 5)]
        p = [value if math.isfinite(value) else 0.0 for value in p]
        if msg.get_type() == "COMMAND_INT":
            lat, lon = msg.x / 1e7, msg.y / 1e7
        else:
            lat, lon = float(msg.param5), float(msg.param6)
        result = self._run_command(command, p, lat, lon, msg)
        self._note_command(command, result, tuple(p))
        if result is not None:
            self._emit(self._command_ack(msg, command, result))
        if command == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and result == 0:
            self._reboot_requested = True  # at the next step, after the ack has gone out

    def _run_command(self, command: int, p: list[float], lat: float, lon: float, msg) -> int:
        ok = mavlink.MAV_RESULT_ACCEPTED
        if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm(p[0] >= 0.5, force=round(p[1]) == FORCE_ARM_MAGIC)
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            return self._set_mode_from_base_custom(int(p[0]), int(p[1]), int(p[2]))
        if command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self._enter_mode(Mode.RTL, checked=True)
        if command == mavlink.MAV_CMD_MISSION_START:
            result = self._enter_mode(Mode.AUTO, checked=True)
            if result == ok and p[0] > 0:
                self._set_current(int(p[0]))
            return result
        if command == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            if not 0 <= int(p[0]) < max(1, len(self.items)):
                return mavlink.MAV_RESULT_DENIED
            self._set_current(int(p[0]))
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT))
            return ok
        if command == mavlink.MAV_CMD_DO_REPOSITION:
            return self._reposition(p[0], lat, lon)
        if command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            if p[1] > 0:
                self.speed_override_mps = p[1]
            return ok
        if command == mavlink.MAV_CMD_DO_SET_HOME:
            if p[0] >= 0.5:
                self.home_local = self.boat.position
            elif _is_position(lat, lon) and (lat, lon) != (0.0, 0.0):
                self.home_local = self.frame.to_local(lat, lon)
            else:
                return mavlink.MAV_RESULT_DENIED
            return ok
        if command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            replies = self.stream(int(p[0]))
            self._emit(*replies)
            return ok if replies else mavlink.MAV_RESULT_UNSUPPORTED
        if command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
            return ok
        if command == mavlink.MAV_CMD_GET_HOME_POSITION:
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_HOME_POSITION))
            return ok
        if command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_interval(int(p[0]), p[1])
        if command == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
            return ok if round(p[0]) == 1 else mavlink.MAV_RESULT_UNSUPPORTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _note_command(self, command: int, result: int, params: tuple[float, ...]) -> None:
        self.instructions.append(Instruction(self._wall_s, "command", command, result, params))

    def _command_ack(self, msg, command: int, result: int):
        return mavlink.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )

    def _arm(self, arm: bool, force: bool) -> int:
        if arm and not force and (self.gps_lost or self.battery_remaining <= 0):
            self._statustext("PreArm: no GPS fix or battery empty", mavlink.MAV_SEVERITY_CRITICAL)
            return mavlink.MAV_RESULT_FAILED
        changed = arm != self.armed
        self.armed = arm
        self.hold_point = self.boat.position
        if changed:
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_HEARTBEAT))
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_mode_from_base_custom(self, base_mode: int, custom: int, px4_sub: int) -> int:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if self.flavour is Flavour.PX4 and custom < 256:  # DO_SET_MODE: main and sub apart
            mode = decode_px4_mode(custom, px4_sub)
        else:
            mode = decode_custom_mode(self.flavour, custom)
        if mode is None:
            return mavlink.MAV_RESULT_DENIED
        return self._enter_mode(mode, checked=True)

    def _enter_mode(self, mode: Mode, checked: bool) -> int:
        if mode is Mode.AUTO:
            has_mission = len(self.items) > self.first_mission_seq
            if checked and self.flavour is Flavour.ARDUPILOT and not has_mission:
                self._statustext("No Mission. Can't set AUTO.", mavlink.MAV_SEVERITY_WARNING)
                return mavlink.MAV_RESULT_FAILED
            if self.runner is not None and self.runner.finished:
                self.runner.set_current(self.first_mission_seq)  # AUTO again restarts it
        self.guided_target = None  # a reposition lasts until the next mode change
        changed = mode is not self.mode
        self.mode = mode
        self.hold_point = self.boat.position
        if changed:
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_HEARTBEAT))
        return mavlink.MAV_RESULT_ACCEPTED

    def _reposition(self, speed_mps: float, lat: float, lon: float) -> int:
        if not _is_position(lat, lon):
            return mavlink.MAV_RESULT_DENIED
        # PX4 repositions in Hold (AUTO_LOITER); ArduPilot in GUIDED.
        self._enter_mode(Mode.HOLD if self.flavour is Flavour.PX4 else Mode.GUIDED, checked=False)
        self.guided_target = self.frame.to_local(lat, lon)
        self.guided_speed_mps = speed_mps if speed_mps > 0 else None
        return mavlink.MAV_RESULT_ACCEPTED

    def _on_position_target(self, msg) -> None:
        ignore_position = mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
        lat, lon = msg.lat_int / 1e7, msg.lon_int / 1e7
        if self.mode is not Mode.GUIDED or int(msg.type_mask) & ignore_position:
            return
        if _is_position(lat, lon):
            self.guided_target = self.frame.to_local(lat, lon)

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in telemetry.DEFAULT_INTERVALS_S:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if interval_us < 0:
            self.stream_intervals_s[msg_id] = None
        elif interval_us == 0:
            self.stream_intervals_s[msg_id] = telemetry.DEFAULT_INTERVALS_S[msg_id]
        else:
            self.stream_intervals_s[msg_id] = interval_us / 1e6
        return mavlink.MAV_RESULT_ACCEPTED

    def _on_param(self, msg) -> None:
        kind = msg.get_type()
        names = list(self.params)
        if kind == "PARAM_REQUEST_LIST":
            for index, name in enumerate(names):
                self._emit(telemetry.param_value(self, name, index))
            return
        name = msg.param_id
        if kind == "PARAM_REQUEST_READ" and msg.param_index >= 0:
            if msg.param_index >= len(names):
                return
            name = names[msg.param_index]
        if name not in self.params:
            return  # as ArduPilot: an unknown parameter gets no answer
        if kind == "PARAM_SET":
            self._set_param(name, float(msg.param_value))
        self._emit(telemetry.param_value(self, name, names.index(name)))

    def _set_param(self, name: str, value: float) -> None:
        self.params[name] = value
        if name in ("WP_SPEED", "CRUISE_SPEED", "MPC_XY_CRUISE") and value > 0:
            self.speed_override_mps = value
        elif name in ("WP_RADIUS", "NAV_ACC_RAD") and value > 0:
            self.acceptance_radius_m = value

    # --- mission (MissionStore for the protocol) -----------------------------------------

    def download_items(self) -> tuple[MissionItem, ...]:
        items = self.items
        if self.flavour.home_is_item_0:
            home = home_item(*self.home_deg)
            items = (home, *items[1:])
        current = self.current_seq if self.runner is not None else -1
        return tuple(replace(item, current=int(item.seq == current)) for item in items)

    def accept_upload(self, items: tuple[MissionItem, ...]) -> int:
        result = self._install_upload(items)
        self.instructions.append(Instruction(self._wall_s, "mission", 0, result, items=items))
        return result

    def _install_upload(self, items: tuple[MissionItem, ...]) -> int:
        navigable = items[self.first_mission_seq :]
        for item in navigable:
            if item.has_position:
                if not -90 <= item.lat_deg <= 90:
                    return self._reject(mavlink.MAV_MISSION_INVALID_PARAM5_X, item.seq)
                if not -180 <= item.lon_deg <= 180:
                    return self._reject(mavlink.MAV_MISSION_INVALID_PARAM6_Y, item.seq)
        unlucky = self._fault_rng.random() < self.config.faults.rejection_probability
        forbidden = [it.seq for it in navigable if it.has_position and self._forbidden(it)]
        if forbidden or unlucky:
            return self._reject(mavlink.MAV_MISSION_DENIED, forbidden[0] if forbidden else None)
        self.items = tuple(replace(item, seq=i) for i, item in enumerate(items))
        self.runner = MissionRunner(
            self.items, self.first_mission_seq, self.frame.to_local, self.acceptance_radius_m
        )
        self.uploads_accepted += 1
        self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT))
        return mavlink.MAV_MISSION_ACCEPTED

    def clear_mission(self) -> None:
        accepted = mavlink.MAV_MISSION_ACCEPTED
        self.instructions.append(Instruction(self._wall_s, "mission", 0, accepted))
        self.items = ()
        self.runner = None
        self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT))

    def should_stall_upload(self) -> bool:
        return self._fault_rng.random() < self.config.faults.upload_timeout_probability

    def _reject(self, result: int, seq: int | None) -> int:
        self.uploads_rejected += 1
        where = f" (item {seq})" if seq is not None else ""
        self._statustext(f"Mission rejected{where}", mavlink.MAV_SEVERITY_WARNING)
        return result

    def _forbidden(self, item: MissionItem) -> bool:
        faults = self.config.faults
        if faults.in_no_go_zone(item.lat_deg, item.lon_deg):
            return True
        if self._rejected_cells and self.config.scenario is not None:
            row, col = self.config.scenario.grid.georef.cell_of_latlon(item.lat_deg, item.lon_deg)
            return (int(row), int(col)) in self._rejected_cells
        return False

    def _set_current(self, seq: int) -> None:
        if self.runner is not None and 0 <= seq < len(self.items):
            self.runner.set_current(seq)

    # --- physics -------------------------------------------------------------------------

    @property
    def _speed(self) -> float:
        return self.speed_override_mps or self.config.boat.cruise_speed_mps

    def _steering(self) -> tuple[tuple[float, float] | None, float | None]:
        """Where the motors push the boat now, and at what speed (None = cruise)."""
        if not self.armed or self.mode is Mode.MANUAL:
            return None, None
        if self.mode is Mode.HOLD:  # idle, unless PX4 is repositioning
            if self.guided_target is None:
                return None, None
            return self._keep_station(self.guided_target), self.guided_speed_mps
        if self.mode is Mode.RTL:
            return self._keep_station(self.home_local), None
        if self.mode is Mode.GUIDED:
            if self.guided_target is not None:
                return self._keep_station(self.guided_target), self.guided_speed_mps
            return self._keep_station(self.hold_point), None
        if self.runner is None:
            return self._keep_station(self.hold_point), None
        steering, events = self.runner.update(self.boat.position, self.home_local, self.sim_time_s)
        for kind, seq in events:
            self._on_mission_event(kind, seq)
        if steering.target is None:
            return self._keep_station(self.hold_point), steering.speed_mps
        if self.runner.finished:
            return self._keep_station(steering.target), steering.speed_mps
        return steering.target, steering.speed_mps

    def _keep_station(self, point: tuple[float, float]) -> tuple[float, float] | None:
        """Drive to a point, idling within a small dead band around it."""
        inside = distance_m(self.boat.position, point) <= STATION_KEEPING_M
        return None if inside else point

    def _on_mission_event(self, kind: str, seq: int) -> None:
        if kind == "reached":
            self.reached.append((seq, self.sim_time_s))
            # The position where it was reached goes first: at a high speed-up the last
            # streamed position can be a whole cell behind.
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT))
            self._emit(mavlink.MAVLink_mission_item_reached_message(seq))
            self._statustext(f"Reached waypoint #{seq}", mavlink.MAV_SEVERITY_INFO)
            # A fresh reading at the station, so the sample matches the waypoint.
            self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT))
        self._emit(*self.stream(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT))

    def _drain_battery(self, dt_s: float) -> None:
        current = self.battery_current_a if self.armed else self.config.current_idle_a
        self.battery_used_ah += current * dt_s / 3600.0

    # --- scheduled faults ----------------------------------------------------------------

    def _apply_scheduled_faults(self) -> None:
        t = self.fault_time_s
        while self._reboots and self._reboots[0] <= t:
            self._reboots.pop(0)
            self.reboot()
        while self._operator_modes and self._operator_modes[0].at_s <= t:
            change: OperatorModeChange = self._operator_modes.pop(0)
            self._enter_mode(change.mode, checked=False)

    # --- outbox --------------------------------------------------------------------------

    def _emit(self, *messages) -> None:
        self._outbox.extend(messages)

    def _statustext(self, text: str, severity: int) -> None:
        self._emit(mavlink.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0))

    def _take_outbox(self) -> list:
        out, self._outbox = self._outbox, []
        return out


def _is_position(lat_deg: float, lon_deg: float) -> bool:
    """A WGS84 position in degrees (a home or a target off the globe cannot be reported)."""
    return -90 <= lat_deg <= 90 and -180 <= lon_deg <= 180  # False for NaN too
