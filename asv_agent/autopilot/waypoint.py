"""The mission items for "go to this point (and wait there)", per autopilot convention.

Pure: it returns MISSION_ITEM_INT field values; `mavsdk_link` hands them to MissionRaw.

ArduPilot keeps home in slot 0 and never drives to it, so the waypoint is item 1 and item 0
is a placeholder that carries the home position (ArduPilot ignores or overwrites it). PX4 has
no such slot: the waypoint is item 0. A boat works on the surface, so altitudes are 0 m in the
relative-altitude frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_MISSION_TYPE_MISSION = 0


@dataclass(frozen=True)
class RawItem:
    """One MISSION_ITEM_INT; field names match mavsdk's MissionRaw `MissionItem`."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int  # latitude, degE7
    y: int  # longitude, degE7
    z: float  # altitude, m
    mission_type: int = MAV_MISSION_TYPE_MISSION


@dataclass(frozen=True)
class WaypointPlan:
    items: tuple[RawItem, ...]
    waypoint_seq: int  # set current to this one
    final_seq: int  # the last item: reaching it means done (and settled, with a loiter)


def plan_waypoint(
    lat_deg: float,
    lon_deg: float,
    *,
    home_is_item_0: bool,
    home_deg: tuple[float, float] | None = None,
    loiter_s: float = 0.0,
    acceptance_radius_m: float = 3.0,
) -> WaypointPlan:
    """The items that send the vehicle to (lat_deg, lon_deg) and optionally keep it there
    for loiter_s seconds. `home_deg` fills ArduPilot's slot 0 (the target if unknown)."""
    check_position(lat_deg, lon_deg, "target")
    if not (math.isfinite(loiter_s) and loiter_s >= 0):
        raise ValueError(f"loiter_s must be a finite number ≥ 0, not {loiter_s!r}")
    if not (math.isfinite(acceptance_radius_m) and acceptance_radius_m > 0):
        raise ValueError(f"acceptance_radius_m must be > 0, not {acceptance_radius_m!r}")

    items: list[RawItem] = []
    if home_is_item_0:
        home_lat, home_lon = home_deg if home_deg is not None else (lat_deg, lon_deg)
        check_position(home_lat, home_lon, "home")
        items.append(_item(0, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, home_lat, home_lon))
    waypoint_seq = len(items)
    # NAV_WAYPOINT: param1 hold time (none), param2 acceptance radius.
    items.append(
        _item(
            waypoint_seq,
            MAV_FRAME_GLOBAL_RELATIVE_ALT,
            MAV_CMD_NAV_WAYPOINT,
            lat_deg,
            lon_deg,
            current=1,
            param2=acceptance_radius_m,
        )
    )
    if loiter_s > 0:
        # NAV_LOITER_TIME: param1 time, param3 radius (the acceptance radius again).
        items.append(
            _item(
                waypoint_seq + 1,
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MAV_CMD_NAV_LOITER_TIME,
                lat_deg,
                lon_deg,
                param1=loiter_s,
                param3=acceptance_radius_m,
            )
        )
    return WaypointPlan(tuple(items), waypoint_seq=waypoint_seq, final_seq=len(items) - 1)


def _item(
    seq: int,
    frame: int,
    command: int,
    lat_deg: float,
    lon_deg: float,
    *,
    current: int = 0,
    param1: float = 0.0,
    param2: float = 0.0,
    param3: float = 0.0,
) -> RawItem:
    return RawItem(
        seq=seq,
        frame=frame,
        command=command,
        current=current,
        autocontinue=1,
        param1=param1,
        param2=param2,
        param3=param3,
        param4=0.0,
        x=round(lat_deg * 1e7),
        y=round(lon_deg * 1e7),
        z=0.0,
    )


def check_position(lat_deg: float, lon_deg: float, what: str) -> None:
    """Raise ValueError unless (lat_deg, lon_deg) is a finite WGS84 position."""
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
        raise ValueError(f"{what} ({lat_deg}, {lon_deg}) is not a finite position")
    if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0):
        raise ValueError(f"{what} ({lat_deg}, {lon_deg}) is outside WGS84 degrees")
