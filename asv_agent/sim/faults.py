"""Fault injection for the simulated autopilot: what goes wrong, and when.

A `FaultConfig` comes from a YAML file (`load_faults`), from command-line flags, or from code.
Every time in it is seconds since the simulator started, on the clock its `clock` field names:
`sim` (simulation seconds, the default: a fault then happens at the same point of a mission
whatever the speed-up) or `wall` (wall-clock seconds, for faults that test wall-clock timeouts).
Reboots do not reset that clock.

The YAML format (every field optional) is documented in docs/simulator.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from shapely.geometry import Point, Polygon

from asv_agent.config_fields import FieldReader, read_yaml_file
from asv_agent.errors import InputError
from asv_agent.sim.geo import LocalFrame
from asv_agent.sim.modes import Mode, mode_from_name

CLOCKS = ("sim", "wall")


@dataclass(frozen=True)
class Window:
    """A span of time [start_s, start_s + duration_s)."""

    start_s: float
    duration_s: float

    def contains(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s


@dataclass(frozen=True)
class GpsJump:
    """The reported position jumps by (east_m, north_m) for duration_s from at_s."""

    at_s: float
    east_m: float
    north_m: float
    duration_s: float = 10.0

    def contains(self, t_s: float) -> bool:
        return self.at_s <= t_s < self.at_s + self.duration_s


@dataclass(frozen=True)
class OperatorModeChange:
    """At at_s an operator switches the vehicle to `mode` (e.g. takes it out of AUTO)."""

    at_s: float
    mode: Mode


@dataclass(frozen=True)
class NoGoCircle:
    lat_deg: float
    lon_deg: float
    radius_m: float

    def contains(self, lat_deg: float, lon_deg: float) -> bool:
        east_m, north_m = LocalFrame(self.lat_deg, self.lon_deg).to_local(lat_deg, lon_deg)
        return math.hypot(east_m, north_m) <= self.radius_m


@dataclass(frozen=True)
class NoGoPolygon:
    vertices_deg: tuple[tuple[float, float], ...]  # (lat, lon) pairs

    def contains(self, lat_deg: float, lon_deg: float) -> bool:
        # Lat/lon as planar coordinates: exact enough for zones a few km wide.
        polygon = Polygon([(lon, lat) for lat, lon in self.vertices_deg])
        return polygon.covers(Point(lon_deg, lat_deg))


NoGoZone = NoGoCircle | NoGoPolygon


@dataclass(frozen=True)
class FaultConfig:
    """Everything the simulator can be told to get wrong. The default is a healthy vehicle."""

    clock: str = "sim"
    seed: int | None = None  # None: the simulator's seed
    rejection_probability: float = 0.0  # each mission upload is DENIED with this probability
    upload_timeout_probability: float = 0.0  # each upload stops being answered after item 0
    rejected_cells: tuple[tuple[int, int], ...] = ()  # needs the simulator to have a scenario
    no_go_zones: tuple[NoGoZone, ...] = ()
    link_drops: tuple[Window, ...] = ()  # nothing is sent or received
    gps_loss: tuple[Window, ...] = ()  # no fix, no position
    gps_jumps: tuple[GpsJump, ...] = ()
    reboots_at_s: tuple[float, ...] = ()  # mission cleared, disarmed, boot mode, boot time reset
    operator_modes: tuple[OperatorModeChange, ...] = ()

    def __post_init__(self) -> None:
        if self.clock not in CLOCKS:
            raise ValueError(f"clock must be one of {CLOCKS}, not {self.clock!r}")
        for name in ("rejection_probability", "upload_timeout_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be within [0, 1], not {value!r}")

    def link_down(self, t_s: float) -> bool:
        return any(w.contains(t_s) for w in self.link_drops)

    def gps_lost(self, t_s: float) -> bool:
        return any(w.contains(t_s) for w in self.gps_loss)

    def gps_offset_m(self, t_s: float) -> tuple[float, float]:
        east_m = sum(j.east_m for j in self.gps_jumps if j.contains(t_s))
        north_m = sum(j.north_m for j in self.gps_jumps if j.contains(t_s))
        return east_m, north_m

    def in_no_go_zone(self, lat_deg: float, lon_deg: float) -> bool:
        return any(zone.contains(lat_deg, lon_deg) for zone in self.no_go_zones)


def load_faults(path: str | Path) -> FaultConfig:
    """Read a fault file; an unreadable file or a bad field raises InputError naming both."""
    source = str(path)
    data = read_yaml_file(path)
    return faults_from_mapping({} if data is None else data, source)


def faults_from_mapping(data: Any, source: str) -> FaultConfig:
    """Build a FaultConfig from parsed YAML/JSON, validating every field strictly."""
    reader = _Reader(source)
    top = reader.mapping(data, None, {f.name for f in fields(FaultConfig)} | {"reboot_at_s"})
    values: dict[str, Any] = {}
    if "clock" in top:
        values["clock"] = reader.choice(top["clock"], "clock", CLOCKS)
    if "seed" in top:
        values["seed"] = reader.integer(top["seed"], "seed")
    for name in ("rejection_probability", "upload_timeout_probability"):
        if name in top:
            values[name] = reader.number(top[name], name, low=0.0, high=1.0)
    if "rejected_cells" in top:
        values["rejected_cells"] = tuple(
            reader.cell(cell, f"rejected_cells[{i}]")
            for i, cell in enumerate(reader.sequence(top["rejected_cells"], "rejected_cells"))
        )
    if "no_go_zones" in top:
        values["no_go_zones"] = tuple(
            reader.zone(zone, f"no_go_zones[{i}]")
            for i, zone in enumerate(reader.sequence(top["no_go_zones"], "no_go_zones"))
        )
    for name in ("link_drops", "gps_loss"):
        if name in top:
            values[name] = tuple(
                reader.window(w, f"{name}[{i}]")
                for i, w in enumerate(reader.sequence(top[name], name))
            )
    if "gps_jumps" in top:
        values["gps_jumps"] = tuple(
            reader.jump(j, f"gps_jumps[{i}]")
            for i, j in enumerate(reader.sequence(top["gps_jumps"], "gps_jumps"))
        )
    if "reboot_at_s" in top and "reboots_at_s" in top:
        raise InputError(source, "give reboot_at_s or reboots_at_s, not both", "reboot_at_s")
    for name in ("reboot_at_s", "reboots_at_s"):
        if name in top:
            raw = top[name]
            items = raw if isinstance(raw, list) else [raw]
            values["reboots_at_s"] = tuple(
                reader.number(t, f"{name}[{i}]" if isinstance(raw, list) else name, low=0.0)
                for i, t in enumerate(items)
            )
    if "operator_modes" in top:
        values["operator_modes"] = tuple(
            reader.mode_change(m, f"operator_modes[{i}]")
            for i, m in enumerate(reader.sequence(top["operator_modes"], "operator_modes"))
        )
    return FaultConfig(**values)


class _Reader(FieldReader):
    """The generic field readers, plus the fault file's own kinds of value."""

    def cell(self, value: Any, name: str) -> tuple[int, int]:
        row, col = self.pair(value, name)
        return self.integer(row, f"{name}[0]", low=0), self.integer(col, f"{name}[1]", low=0)

    def window(self, value: Any, name: str) -> Window:
        m = self.mapping(value, name, ("start_s", "duration_s"))
        return Window(
            start_s=self.number(self.required(m, "start_s", name), f"{name}.start_s", low=0.0),
            duration_s=self.number(
                self.required(m, "duration_s", name), f"{name}.duration_s", low=0.0
            ),
        )

    def jump(self, value: Any, name: str) -> GpsJump:
        m = self.mapping(value, name, ("at_s", "offset_m", "duration_s"))
        east, north = self.pair(self.required(m, "offset_m", name), f"{name}.offset_m")
        return GpsJump(
            at_s=self.number(self.required(m, "at_s", name), f"{name}.at_s", low=0.0),
            east_m=self.number(east, f"{name}.offset_m[0]"),
            north_m=self.number(north, f"{name}.offset_m[1]"),
            duration_s=self.number(m.get("duration_s", 10.0), f"{name}.duration_s", low=0.0),
        )

    def zone(self, value: Any, name: str) -> NoGoZone:
        m = self.mapping(value, name, ("circle", "polygon"))
        if len(m) != 1:
            raise self.fail(name, "must have exactly one of circle, polygon")
        if "circle" in m:
            where = f"{name}.circle"
            c = self.mapping(m["circle"], where, ("lat", "lon", "radius_m"))
            return NoGoCircle(
                lat_deg=self.number(self.required(c, "lat", where), f"{where}.lat", -90.0, 90.0),
                lon_deg=self.number(self.required(c, "lon", where), f"{where}.lon", -180.0, 180.0),
                radius_m=self.number(
                    self.required(c, "radius_m", where), f"{where}.radius_m", low=0.0
                ),
            )
        where = f"{name}.polygon"
        vertices = self.sequence(m["polygon"], where)
        if len(vertices) < 3:
            raise self.fail(where, "needs at least 3 [lat, lon] vertices")
        points = tuple(self.latlon(v, f"{where}[{i}]") for i, v in enumerate(vertices))
        if not Polygon([(lon, lat) for lat, lon in points]).is_valid:
            raise self.fail(where, "is not a simple polygon (its edges cross)")
        return NoGoPolygon(points)

    def mode_change(self, value: Any, name: str) -> OperatorModeChange:
        m = self.mapping(value, name, ("at_s", "mode"))
        raw_mode = self.required(m, "mode", name)
        try:
            mode = mode_from_name(str(raw_mode))
        except ValueError as error:
            raise self.fail(f"{name}.mode", str(error)) from None
        return OperatorModeChange(
            at_s=self.number(self.required(m, "at_s", name), f"{name}.at_s", low=0.0), mode=mode
        )


__all__ = [
    "FaultConfig",
    "GpsJump",
    "NoGoCircle",
    "NoGoPolygon",
    "NoGoZone",
    "OperatorModeChange",
    "Window",
    "faults_from_mapping",
    "load_faults",
]
