"""The AUTO state machine: items in order, reached once, loiter times waited out."""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from asv_agent.sim.geo import LocalFrame
from asv_agent.sim.kinematics import BoatParams, BoatState, step
from asv_agent.sim.mission import MissionItem, MissionRunner
from tests.sim.sim_helpers import HOME, mission_at_offsets

FRAME = LocalFrame(*HOME)


def fly(runner: MissionRunner, max_s: float = 3000.0, dt_s: float = 0.5):
    """Drive a boat with the runner's steering; returns the events with their times."""
    state, t, events = BoatState(), 0.0, []
    params = BoatParams()
    while t < max_s and not runner.finished:
        steering, new = runner.update(state.position, (0.0, 0.0), t)
        events.extend((kind, seq, t) for kind, seq in new)
        state = step(state, steering.target, dt_s, params, steering.speed_mps)
        t += dt_s
    return events, state


def test_runner_reaches_every_waypoint_once_in_order_after_the_home_item():
    items = mission_at_offsets([(100, 0), (100, 100), (0, 100)])
    runner = MissionRunner(items, 1, FRAME.to_local, acceptance_radius_m=5.0)
    events, _ = fly(runner)
    assert [seq for kind, seq, _ in events if kind == "reached"] == [1, 2, 3]
    assert [seq for kind, seq, _ in events if kind == "current"] == [2, 3]
    assert runner.finished


def test_loiter_time_holds_the_boat_and_is_reached_when_it_completes():
    items = list(mission_at_offsets([(50, 0), (50, 50)]))
    items[1] = replace(items[1], command=mavlink.MAV_CMD_NAV_LOITER_TIME, param1=120.0)
    runner = MissionRunner(tuple(items), 1, FRAME.to_local, acceptance_radius_m=5.0)
    events, _ = fly(runner)
    reached = {seq: t for kind, seq, t in events if kind == "reached"}
    became_current = {seq: t for kind, seq, t in events if kind == "current"}
    # 50 m at no more than 2.5 m/s, then the 120 s loiter, then MISSION_ITEM_REACHED.
    assert reached[1] >= 50.0 / 2.5 + 120.0
    assert became_current[2] >= reached[1]


def test_waypoint_param2_sets_its_own_acceptance_radius():
    items = list(mission_at_offsets([(0, 200)]))
    items[1] = replace(items[1], param2=50.0)
    runner = MissionRunner(tuple(items), 1, FRAME.to_local, acceptance_radius_m=5.0)
    _, state = fly(runner)
    assert 45.0 <= 200.0 - state.north_m <= 50.0


def test_change_speed_item_sets_the_speed_of_the_following_legs():
    items = mission_at_offsets([(0, 100)])
    speed = MissionItem(
        seq=1, frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
        param2=1.2,
    )  # fmt: skip
    mission = (items[0], speed, replace(items[1], seq=2))
    runner = MissionRunner(mission, 1, FRAME.to_local, acceptance_radius_m=5.0)
    steering, _ = runner.update((0.0, 0.0), (0.0, 0.0), 0.0)
    assert steering.speed_mps == 1.2
    assert runner.current == 2


def test_finished_mission_keeps_steering_to_its_last_waypoint():
    items = mission_at_offsets([(30, 0)])
    runner = MissionRunner(items, 1, FRAME.to_local, acceptance_radius_m=5.0)
    fly(runner)
    steering, events = runner.update((0.0, 0.0), (0.0, 0.0), 9999.0)
    assert events == []
    assert steering.target is not None and abs(steering.target[0] - 30.0) < 0.01


def test_set_current_makes_an_item_reachable_again():
    items = mission_at_offsets([(20, 0), (40, 0)])
    runner = MissionRunner(items, 1, FRAME.to_local, acceptance_radius_m=5.0)
    fly(runner)
    runner.set_current(1)
    events, _ = fly(runner)
    assert [seq for kind, seq, _ in events if kind == "reached"] == [1, 2]


def test_px4_style_mission_starts_at_item_0():
    items = mission_at_offsets([(20, 0), (40, 0)], with_home=False)
    runner = MissionRunner(items, 0, FRAME.to_local, acceptance_radius_m=5.0)
    events, _ = fly(runner)
    assert [seq for kind, seq, _ in events if kind == "reached"] == [0, 1]
