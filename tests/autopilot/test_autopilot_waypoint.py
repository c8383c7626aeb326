"""Mission items for one waypoint: ArduPilot's home slot, PX4's plain list, the loiter."""

from __future__ import annotations

import math

import pytest

from asv_agent.autopilot.waypoint import (
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    plan_waypoint,
)
from asv_agent.geodesy import distance_m

TARGET = (-25.31, -57.33)
HOME = (-25.30, -57.35)


def test_ardupilot_plan_puts_home_at_item_0_and_the_waypoint_at_item_1():
    plan = plan_waypoint(*TARGET, home_is_item_0=True, home_deg=HOME)
    home, waypoint = plan.items
    assert (home.seq, waypoint.seq) == (0, 1)
    assert (home.x, home.y) == (round(HOME[0] * 1e7), round(HOME[1] * 1e7))
    assert (waypoint.x, waypoint.y) == (round(TARGET[0] * 1e7), round(TARGET[1] * 1e7))
    assert plan.waypoint_seq == plan.final_seq == 1


def test_px4_plan_starts_with_the_waypoint():
    plan = plan_waypoint(*TARGET, home_is_item_0=False, home_deg=HOME)
    (waypoint,) = plan.items
    assert waypoint.seq == 0
    assert waypoint.command == MAV_CMD_NAV_WAYPOINT
    assert plan.waypoint_seq == plan.final_seq == 0


def test_ardupilot_home_slot_falls_back_to_the_target_when_home_is_unknown():
    plan = plan_waypoint(*TARGET, home_is_item_0=True)
    assert (plan.items[0].x, plan.items[0].y) == (plan.items[1].x, plan.items[1].y)


@pytest.mark.parametrize("home_is_item_0", [True, False])
def test_a_loiter_follows_the_waypoint_at_the_same_place_and_is_the_final_item(home_is_item_0):
    plan = plan_waypoint(*TARGET, home_is_item_0=home_is_item_0, loiter_s=12.5)
    waypoint, loiter = plan.items[-2:]
    assert loiter.command == MAV_CMD_NAV_LOITER_TIME
    assert loiter.param1 == 12.5
    assert (loiter.x, loiter.y) == (waypoint.x, waypoint.y)
    assert plan.final_seq == loiter.seq == waypoint.seq + 1 == plan.waypoint_seq + 1


def test_the_waypoint_is_on_the_surface_with_its_acceptance_radius():
    plan = plan_waypoint(*TARGET, home_is_item_0=False, acceptance_radius_m=4.0)
    (waypoint,) = plan.items
    assert waypoint.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT
    assert waypoint.z == 0.0
    assert waypoint.param2 == 4.0
    assert waypoint.autocontinue == 1


@pytest.mark.parametrize(
    ("lat", "lon", "extra"),
    [
        (91.0, 0.0, {}),
        (0.0, 181.0, {}),
        (math.nan, 0.0, {}),
        (0.0, 0.0, {"loiter_s": -1.0}),
        (0.0, 0.0, {"acceptance_radius_m": 0.0}),
    ],
)
def test_impossible_requests_are_refused_before_anything_is_sent(lat, lon, extra):
    with pytest.raises(ValueError):
        plan_waypoint(lat, lon, home_is_item_0=False, **extra)


def test_distance_along_a_meridian_is_the_arc_length():
    # A quarter meridian on a sphere is πR/2, whatever the longitude.
    assert distance_m(0.0, 12.0, 90.0, 12.0) == pytest.approx(math.pi * 6_371_008.8 / 2)


def test_distance_is_symmetric_and_zero_at_the_same_point():
    assert distance_m(*TARGET, *HOME) == pytest.approx(distance_m(*HOME, *TARGET))
    assert distance_m(*TARGET, *TARGET) == 0.0
