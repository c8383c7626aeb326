"""Importance maps (R_abs0 of the SPEC): how much each visitable cell matters, 0…255.

A homogeneous map is 255 on every visitable cell. A non-homogeneous map is authored as
georeferenced zones, polygons in a GeoJSON file each with an integer `level` property, and
rastered to a grid: **a cell takes the highest level among the zones that contain its centre,
and `default_level` when no zone does**. Authoring zones instead of a matrix keeps the map
independent of the cell size and lets it be checked on any GIS against the shore it describes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from asv_agent.errors import InputError
from asv_agent.lake.geojson import AreaGeometry, area_features, read_geojson
from asv_agent.lake.grid import LakeGrid
from asv_agent.lake.shoreline import to_grid_crs

MAX_IMPORTANCE = 255
PAPER_LEVELS: tuple[int, ...] = (51, 102, 153, 204, 255)  # the paper's five levels (§V-B)
DEFAULT_ZONE_LEVEL = 51  # a cell in no zone is still patrolled, at the lowest of those levels


@dataclass(frozen=True)
class ImportanceZone:
    """A polygon (WGS84 lon/lat) whose cells have importance `level` (0…255)."""

    level: int
    geometry: AreaGeometry
    name: str = ""


def homogeneous_importance(grid: LakeGrid) -> np.ndarray:
    """255 on every visitable cell, 0 elsewhere (uint8)."""
    return np.where(grid.visitable, MAX_IMPORTANCE, 0).astype(np.uint8)


def load_importance_zones(path: str | Path) -> list[ImportanceZone]:
    """Read importance zones from GeoJSON: Polygon/MultiPolygon features with an integer `level`."""
    source = str(path)
    zones = []
    for feature in area_features(read_geojson(path), source):
        field = f"{feature.field}.properties.level"
        if "level" not in feature.properties:
            raise InputError(source, "missing: every zone needs an integer level 0…255", field)
        level = feature.properties["level"]
        if isinstance(level, bool) or not isinstance(level, int) or not 0 <= level <= 255:
            raise InputError(source, f"must be an integer 0…255, not {level!r}", field)
        name = feature.properties.get("name", "")
        zones.append(ImportanceZone(level, feature.geometry, str(name)))
    return zones


def raster_importance(
    grid: LakeGrid,
    zones: Sequence[ImportanceZone],
    default_level: int = DEFAULT_ZONE_LEVEL,
) -> np.ndarray:
    """Raster zones to a uint8 map: the highest level of the zones containing each cell centre.

    Cells in no zone get `default_level`; cells that are not visitable get 0.
    """
    if not 0 <= default_level <= 255:
        raise ValueError(f"default_level must be 0…255, not {default_level}")
    easting, northing = grid.georef.cell_centre_xy(*np.indices(grid.shape))
    levels = np.full(grid.shape, -1, dtype=np.int16)
    for zone in zones:
        inside = shapely.contains_xy(to_grid_crs(zone.geometry, grid.georef), easting, northing)
        levels = np.where(inside, np.maximum(levels, zone.level), levels)
    levels = np.where(levels < 0, default_level, levels)
    return np.where(grid.visitable, levels, 0).astype(np.uint8)


def level_counts(importance: np.ndarray, visitable: np.ndarray) -> dict[int, int]:
    """How many visitable cells have each importance level, by increasing level."""
    on_water = np.asarray(importance)[np.asarray(visitable, dtype=bool)]
    values, counts = np.unique(on_water, return_counts=True)
    return {int(v): int(c) for v, c in zip(values, counts, strict=True)}
