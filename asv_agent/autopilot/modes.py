"""Flight modes from HEARTBEAT, decoded here rather than taken from MAVSDK.

MAVSDK's `Telemetry.FlightMode` is PX4's list. For ArduPilot Rover it reports LOITER,
SMART_RTL and STEERING as UNKNOWN and GUIDED as OFFBOARD, which loses what the daemon has to
tell apart ("did an operator leave AUTO?"). HEARTBEAT.custom_mode has it all: ArduPilot Rover
numbers its modes (Rover/mode.h); PX4 packs a main mode in bits 16–23 and a sub mode in bits
24–31 (px4_custom_mode.h).
"""

from __future__ import annotations

from asv_agent.autopilot.interface import AutopilotKind, FlightMode

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128

_M, _H, _A, _G, _R, _O = (
    FlightMode.MANUAL,
    FlightMode.HOLD,
    FlightMode.AUTO,
    FlightMode.GUIDED,
    FlightMode.RTL,
    FlightMode.OTHER,
)

# custom_mode → (name, normalised mode)
ARDUPILOT_ROVER_MODES: dict[int, tuple[str, FlightMode]] = {
    0: ("MANUAL", _M),
    1: ("ACRO", _M),
    3: ("STEERING", _M),
    4: ("HOLD", _H),
    5: ("LOITER", _H),
    6: ("FOLLOW", _O),
    7: ("SIMPLE", _M),
    8: ("DOCK", _O),
    9: ("CIRCLE", _O),
    10: ("AUTO", _A),
    11: ("RTL", _R),
    12: ("SMART_RTL", _R),
    15: ("GUIDED", _G),
    16: ("INITIALISING", _O),
}

PX4_MAIN_AUTO = 4
# main mode → (name, normalised mode); AUTO is split by sub mode below.
PX4_MAIN_MODES: dict[int, tuple[str, FlightMode]] = {
    1: ("MANUAL", _M),
    2: ("ALTCTL", _M),
    3: ("POSCTL", _M),
    5: ("ACRO", _M),
    6: ("OFFBOARD", _G),
    7: ("STABILIZED", _M),
    8: ("RATTITUDE", _M),
    9: ("SIMPLE", _M),
    10: ("TERMINATION", _O),
}
PX4_AUTO_SUB_MODES: dict[int, tuple[str, FlightMode]] = {
    1: ("AUTO.READY", _O),
    2: ("AUTO.TAKEOFF", _O),
    3: ("AUTO.LOITER", _H),  # also where PX4 goes for a DO_REPOSITION
    4: ("AUTO.MISSION", _A),
    5: ("AUTO.RTL", _R),
    6: ("AUTO.LAND", _O),
    8: ("AUTO.FOLLOW_TARGET", _O),
    9: ("AUTO.PRECLAND", _O),
    10: ("AUTO.VTOL_TAKEOFF", _O),
}


def decode_flight_mode(
    autopilot: AutopilotKind, base_mode: int, custom_mode: int
) -> tuple[FlightMode, str]:
    """(normalised mode, the autopilot's name for it) from HEARTBEAT base_mode/custom_mode."""
    if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return FlightMode.OTHER, f"base_mode={base_mode}"
    if autopilot is AutopilotKind.ARDUPILOT:
        name, mode = ARDUPILOT_ROVER_MODES.get(custom_mode, (f"MODE_{custom_mode}", _O))
        return mode, name
    if autopilot is AutopilotKind.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main == PX4_MAIN_AUTO:
            name, mode = PX4_AUTO_SUB_MODES.get(sub, (f"AUTO.{sub}", _O))
        else:
            name, mode = PX4_MAIN_MODES.get(main, (f"MAIN_{main}", _O))
        return mode, name
    return FlightMode.OTHER, f"custom_mode={custom_mode}"


def is_armed(base_mode: int) -> bool:
    return bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
