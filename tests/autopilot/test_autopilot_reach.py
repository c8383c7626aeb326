"""Reach tracking: the vehicle's report, its progress, the GPS fallback, and nothing stale."""

from __future__ import annotations

import pytest

from asv_agent.autopilot.interface import ReachSource
from asv_agent.autopilot.reach import Target
from asv_agent.sim.geo import LocalFrame

TARGET = (-25.30, -57.35)
FAR = LocalFrame(*TARGET).to_geodetic(0.0, 100.0)
NEAR = LocalFrame(*TARGET).to_geodetic(3.0, 4.0)  # 5 m from the target


def test_the_vehicles_mission_item_reached_counts_for_that_item_only():
    target = Target(*TARGET, is_goto=False)
    target.on_item_reached(1)
    event = target.reached(1, FAR)
    assert event.source is ReachSource.MISSION_ITEM_REACHED and event.seq == 1
    assert event.distance_m == pytest.approx(100.0, rel=1e-3)
    assert target.reached(2, FAR) is None


def test_moving_on_to_a_later_item_means_the_earlier_ones_were_reached():
    target = Target(*TARGET, is_goto=False)
    target.on_current(1)
    target.on_current(3)
    assert target.reached(1, None).source is ReachSource.MISSION_PROGRESS
    assert target.reached(2, None).source is ReachSource.MISSION_PROGRESS
    assert target.reached(3, None) is None


def test_a_stale_current_item_from_the_previous_mission_is_not_progress():
    # ArduPilot reports the old mission's index (2) until it takes the new current item (1).
    target = Target(*TARGET, is_goto=False)
    target.on_current(2)
    target.on_current(1)
    assert target.reached(1, None) is None
    target.on_current(2)
    assert target.reached(1, None).source is ReachSource.MISSION_PROGRESS


def test_the_first_current_item_seen_is_a_baseline_not_progress():
    target = Target(*TARGET, is_goto=False)
    target.on_current(5)
    assert all(target.reached(seq, None) is None for seq in range(6))


def test_the_distance_fallback_counts_only_when_asked_and_close_enough():
    target = Target(*TARGET, is_goto=False)
    assert target.reached(1, NEAR) is None
    assert target.reached(1, NEAR, fallback_distance_m=4.0) is None
    event = target.reached(1, NEAR, fallback_distance_m=6.0)
    assert event.source is ReachSource.DISTANCE
    assert event.distance_m == pytest.approx(5.0, rel=1e-3)
    assert target.reached(1, None, fallback_distance_m=6.0) is None  # no position, no fallback


def test_a_goto_target_ignores_mission_progress_but_takes_a_guided_reached_report():
    target = Target(*TARGET, is_goto=True)
    target.on_current(1)
    target.on_current(2)
    assert target.reached(None, FAR) is None
    target.on_item_reached(0)  # ArduPilot Rover at a GUIDED destination
    assert target.reached(None, FAR).source is ReachSource.MISSION_ITEM_REACHED
