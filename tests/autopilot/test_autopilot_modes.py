"""HEARTBEAT decoding: every mode the simulated autopilot can be in reads back as itself."""

from __future__ import annotations

import pytest

from asv_agent.autopilot.interface import AutopilotKind, FlightMode
from asv_agent.autopilot.modes import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    decode_flight_mode,
    is_armed,
)
from asv_agent.sim.modes import Flavour, Mode, encode_custom_mode

CUSTOM = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
KINDS = {Flavour.ARDUPILOT: AutopilotKind.ARDUPILOT, Flavour.PX4: AutopilotKind.PX4}


@pytest.mark.parametrize("flavour", list(Flavour))
@pytest.mark.parametrize("mode", list(Mode))
def test_every_simulator_mode_decodes_to_the_same_normalised_mode(flavour, mode):
    # The simulator's encoder is independent of ours: it was written from the same headers.
    decoded, raw = decode_flight_mode(KINDS[flavour], CUSTOM, encode_custom_mode(flavour, mode))
    assert decoded == FlightMode(mode.value)
    assert raw


@pytest.mark.parametrize(
    ("custom_mode", "expected", "raw"),
    [
        (5, FlightMode.HOLD, "LOITER"),
        (12, FlightMode.RTL, "SMART_RTL"),
        (3, FlightMode.MANUAL, "STEERING"),
        (6, FlightMode.OTHER, "FOLLOW"),
        (99, FlightMode.OTHER, "MODE_99"),
    ],
)
def test_ardupilot_rover_modes_that_mavsdk_reports_as_unknown_keep_their_meaning(
    custom_mode, expected, raw
):
    assert decode_flight_mode(AutopilotKind.ARDUPILOT, CUSTOM, custom_mode) == (expected, raw)


@pytest.mark.parametrize(
    ("main", "sub", "expected", "raw"),
    [
        (4, 4, FlightMode.AUTO, "AUTO.MISSION"),
        (4, 3, FlightMode.HOLD, "AUTO.LOITER"),
        (4, 5, FlightMode.RTL, "AUTO.RTL"),
        (4, 6, FlightMode.OTHER, "AUTO.LAND"),
        (3, 0, FlightMode.MANUAL, "POSCTL"),
        (6, 0, FlightMode.GUIDED, "OFFBOARD"),
    ],
)
def test_px4_main_and_sub_modes_are_split_from_custom_mode(main, sub, expected, raw):
    custom_mode = (sub << 24) | (main << 16)
    assert decode_flight_mode(AutopilotKind.PX4, CUSTOM, custom_mode) == (expected, raw)


def test_custom_mode_is_ignored_without_the_custom_mode_flag():
    mode, _ = decode_flight_mode(AutopilotKind.ARDUPILOT, 0, 10)
    assert mode is FlightMode.OTHER


def test_an_unknown_flight_stack_reports_other():
    assert decode_flight_mode(AutopilotKind.OTHER, CUSTOM, 10)[0] is FlightMode.OTHER


def test_armed_is_the_safety_armed_flag():
    assert is_armed(CUSTOM | MAV_MODE_FLAG_SAFETY_ARMED)
    assert not is_armed(CUSTOM)
