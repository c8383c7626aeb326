"""Flight modes and how each autopilot flavour encodes them in HEARTBEAT.custom_mode.

The simulator has five behaviours (`Mode`). ArduPilot Rover numbers its modes directly in
custom_mode; PX4 packs a main mode in bits 16–23 and a sub mode in bits 24–31.
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class Flavour(enum.Enum):
    """Which autopilot the simulator pretends to be."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"

    @property
    def mav_autopilot(self) -> int:
        if self is Flavour.ARDUPILOT:
            return mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        return mavlink.MAV_AUTOPILOT_PX4

    @property
    def home_is_item_0(self) -> bool:
        """ArduPilot keeps home in mission slot 0 and never navigates to it; PX4 does not."""
        return self is Flavour.ARDUPILOT


class Mode(enum.Enum):
    """What the simulated boat does."""

    MANUAL = "MANUAL"  # no RC in the simulator: motors idle, the boat drifts
    HOLD = "HOLD"  # motors idle, the boat drifts
    AUTO = "AUTO"  # follow the mission, station-keep at its end
    GUIDED = "GUIDED"  # go to the guided target (DO_REPOSITION), station-keep there
    RTL = "RTL"  # go home, station-keep there


# ArduPilot Rover mode numbers (Rover/mode.h).
ARDUPILOT_ROVER_MODES: dict[Mode, int] = {
    Mode.MANUAL: 0,
    Mode.HOLD: 4,
    Mode.AUTO: 10,
    Mode.RTL: 11,
    Mode.GUIDED: 15,
}

# PX4 (main mode, sub mode), from px4_custom_mode.h. PX4 reports a reposition as Hold
# (AUTO_LOITER); the simulator maps its guided behaviour to OFFBOARD when set by mode.
PX4_MAIN_MANUAL = 1
PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_SUB_AUTO_LOITER = 3
PX4_SUB_AUTO_MISSION = 4
PX4_SUB_AUTO_RTL = 5
PX4_MODES: dict[Mode, tuple[int, int]] = {
    Mode.MANUAL: (PX4_MAIN_MANUAL, 0),
    Mode.HOLD: (PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER),
    Mode.AUTO: (PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_SUB_AUTO_RTL),
    Mode.GUIDED: (PX4_MAIN_OFFBOARD, 0),
}


def encode_custom_mode(flavour: Flavour, mode: Mode) -> int:
    """HEARTBEAT.custom_mode for a mode."""
    if flavour is Flavour.ARDUPILOT:
        return ARDUPILOT_ROVER_MODES[mode]
    main, sub = PX4_MODES[mode]
    return (sub << 24) | (main << 16)


def decode_custom_mode(flavour: Flavour, custom_mode: int) -> Mode | None:
    """The mode a custom_mode names, or None when the simulator has no such mode."""
    if flavour is Flavour.ARDUPILOT:
        for mode, number in ARDUPILOT_ROVER_MODES.items():
            if number == custom_mode:
                return mode
        return None
    return decode_px4_mode((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)


def decode_px4_mode(main: int, sub: int) -> Mode | None:
    """The mode for a PX4 (main, sub) pair; AUTO with sub mode 0 is taken as mission."""
    if main == PX4_MAIN_AUTO and sub == 0:
        return Mode.AUTO
    for mode, pair in PX4_MODES.items():
        if pair == (main, sub):
            return mode
    return None


def mode_from_name(name: str | Mode) -> Mode:
    """A mode from its name, case-insensitive (raises ValueError naming the choices)."""
    if isinstance(name, Mode):
        return name
    try:
        return Mode(name.strip().upper())
    except ValueError:
        choices = ", ".join(m.value for m in Mode)
        raise ValueError(f"unknown mode {name!r} (choices: {choices})") from None
