"""Boat kinematics: a unicycle with a turn-rate limit, an acceleration limit and a water current.

Pure functions on an immutable state. Heading is a compass bearing in radians (0 north,
clockwise); positions are local east/north metres (`geo.LocalFrame`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class BoatParams:
    """What the hull and thrusters can do."""

    cruise_speed_mps: float = 2.0
    max_turn_rate_dps: float = 30.0
    accel_mps2: float = 0.5
    current_east_mps: float = 0.0  # water current, which carries the boat whatever it does
    current_north_mps: float = 0.0
    arrive_slowdown_m: float = 4.0  # within this distance of the target the boat slows down


@dataclass(frozen=True)
class BoatState:
    east_m: float = 0.0
    north_m: float = 0.0
    heading_rad: float = 0.0
    speed_mps: float = 0.0  # through the water, along the heading

    @property
    def position(self) -> tuple[float, float]:
        return self.east_m, self.north_m


def bearing_rad(from_xy: tuple[float, float], to_xy: tuple[float, float]) -> float:
    """Compass bearing from one local point to another, in [0, 2π)."""
    return math.atan2(to_xy[0] - from_xy[0], to_xy[1] - from_xy[1]) % math.tau


def wrap_pi(angle_rad: float) -> float:
    """An angle folded into [-π, π)."""
    return (angle_rad + math.pi) % math.tau - math.pi


def step(
    state: BoatState,
    target: tuple[float, float] | None,
    dt_s: float,
    params: BoatParams,
    speed_mps: float | None = None,
) -> BoatState:
    """Advance the boat by dt_s, steering towards `target`, or with idle motors when None.

    The boat turns towards the target at most max_turn_rate, and slows down when the target is
    behind it or close, so that it can always reach a point however small the turn-rate limit.
    """
    cruise = params.cruise_speed_mps if speed_mps is None else speed_mps
    heading = state.heading_rad
    if target is None:
        wanted_speed = 0.0
    else:
        distance = math.hypot(target[0] - state.east_m, target[1] - state.north_m)
        error = wrap_pi(bearing_rad(state.position, target) - heading)
        max_turn = math.radians(params.max_turn_rate_dps) * dt_s
        heading = (heading + max(-max_turn, min(max_turn, error))) % math.tau
        # Slow when the target is abeam or behind (a tighter turn), and when close (no overshoot).
        alignment = max(0.1, math.cos(min(abs(error), math.pi / 2)))
        closeness = min(1.0, distance / params.arrive_slowdown_m)
        wanted_speed = cruise * alignment * max(0.1, closeness)
    max_dv = params.accel_mps2 * dt_s
    speed = state.speed_mps + max(-max_dv, min(max_dv, wanted_speed - state.speed_mps))
    mean_speed = 0.5 * (speed + state.speed_mps)
    east = state.east_m + (mean_speed * math.sin(heading) + params.current_east_mps) * dt_s
    north = state.north_m + (mean_speed * math.cos(heading) + params.current_north_mps) * dt_s
    return replace(state, east_m=east, north_m=north, heading_rad=heading, speed_mps=speed)


def ground_velocity(state: BoatState, params: BoatParams) -> tuple[float, float]:
    """(east, north) velocity over the ground, in m/s: the boat's own plus the current's."""
    return (
        state.speed_mps * math.sin(state.heading_rad) + params.current_east_mps,
        state.speed_mps * math.cos(state.heading_rad) + params.current_north_mps,
    )
