"""The boat's kinematics: it reaches what it steers to, within its turn-rate limit."""

from __future__ import annotations

import math

import pytest

from asv_agent.sim.geo import LocalFrame, distance_m
from asv_agent.sim.kinematics import BoatParams, BoatState, step, wrap_pi


def run_until_near(state, target, params, radius_m=1.0, dt_s=0.5, max_s=3600.0):
    t = 0.0
    while distance_m(state.position, target) > radius_m and t < max_s:
        state = step(state, target, dt_s, params)
        t += dt_s
    return state, t


@pytest.mark.parametrize("target", [(300.0, 0.0), (-200.0, 150.0), (0.0, -50.0), (5.0, 5.0)])
def test_boat_reaches_a_target_in_any_direction(target):
    params = BoatParams()
    state, _ = run_until_near(BoatState(heading_rad=0.0), target, params)
    assert distance_m(state.position, target) <= 1.0


def test_boat_behind_a_tight_turn_limit_still_reaches_a_close_target():
    params = BoatParams(max_turn_rate_dps=3.0)  # turn radius ≈ 38 m at cruise
    state, _ = run_until_near(BoatState(heading_rad=0.0), (10.0, -10.0), params)
    assert distance_m(state.position, (10.0, -10.0)) <= 1.0


def test_heading_changes_no_faster_than_the_turn_rate_limit():
    params = BoatParams(max_turn_rate_dps=20.0)
    state = BoatState(heading_rad=0.0, speed_mps=2.0)
    dt_s = 0.25
    for _ in range(40):
        new = step(state, (-100.0, -100.0), dt_s, params)  # behind: a hard turn
        turned_deg = math.degrees(abs(wrap_pi(new.heading_rad - state.heading_rad)))
        assert turned_deg <= 20.0 * dt_s + 1e-9
        state = new


def test_speed_settles_at_cruise_on_a_long_straight_leg():
    params = BoatParams(cruise_speed_mps=2.0)
    state = BoatState(heading_rad=0.0)
    for _ in range(100):
        state = step(state, (0.0, 10_000.0), 0.5, params)
    assert state.speed_mps == pytest.approx(2.0)
    assert state.north_m == pytest.approx(2.0 * 50.0 - 2.0**2 / (2 * 0.5), abs=1.0)


def test_idle_boat_drifts_with_the_current():
    params = BoatParams(current_east_mps=0.3, current_north_mps=-0.1)
    state = BoatState()
    for _ in range(20):
        state = step(state, None, 0.5, params)
    assert state.east_m == pytest.approx(3.0)
    assert state.north_m == pytest.approx(-1.0)


def test_local_frame_round_trips_and_measures_metres():
    frame = LocalFrame(-25.3, -57.35)
    lat, lon = frame.to_geodetic(1234.0, -567.0)
    east, north = frame.to_local(lat, lon)
    assert (east, north) == pytest.approx((1234.0, -567.0), abs=1e-6)
    # One minute of latitude is one nautical mile (1852 m) to within 0.5 %.
    assert frame.to_local(-25.3 + 1 / 60, -57.35)[1] == pytest.approx(1852.0, rel=5e-3)
