"""Importance maps: homogeneous, rastered from zones, and the built-in non-homogeneous Ypacaraí."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from asv_agent.lake.catalog import YPACARAI_IMPORTANCE_ZONES, load_scenario
from asv_agent.lake.grid import Georeference, LakeGrid
from asv_agent.lake.importance import (
    PAPER_LEVELS,
    ImportanceZone,
    homogeneous_importance,
    level_counts,
    load_importance_zones,
    raster_importance,
)

GEOREF = Georeference(32721, 459_940.0, 7_208_240.0, 580.0)


def zone_over_cells(level, rows, cols) -> ImportanceZone:
    """A lon/lat zone covering the cells rows[0]..rows[1] × cols[0]..cols[1] (inclusive)."""
    e0, n0, size = GEOREF.origin_easting_m, GEOREF.origin_northing_m, GEOREF.cell_size_m
    west, east = e0 + cols[0] * size + 1, e0 + (cols[1] + 1) * size - 1
    north, south = n0 - rows[0] * size - 1, n0 - (rows[1] + 1) * size + 1
    lat, lon = GEOREF.unproject([west, east, east, west], [south, south, north, north])
    return ImportanceZone(level, Polygon(list(zip(lon, lat, strict=True))))


@pytest.fixture
def grid():
    visitable = np.ones((4, 5), dtype=bool)
    visitable[0, 0] = False
    return LakeGrid(GEOREF, visitable)


def test_homogeneous_importance_is_255_on_water_and_0_on_land(grid):
    importance = homogeneous_importance(grid)
    assert importance.dtype == np.uint8
    assert (importance[grid.visitable] == 255).all() and importance[0, 0] == 0


def test_a_cell_takes_the_highest_level_of_the_zones_containing_its_centre(grid):
    zones = [zone_over_cells(102, (0, 3), (0, 2)), zone_over_cells(204, (1, 2), (1, 3))]
    importance = raster_importance(grid, zones, default_level=51)
    expected = np.array(
        [
            [0, 102, 102, 51, 51],
            [102, 204, 204, 204, 51],
            [102, 204, 204, 204, 51],
            [102, 102, 102, 51, 51],
        ]
    )
    np.testing.assert_array_equal(importance, expected)
    # The order of the zones does not matter.
    np.testing.assert_array_equal(raster_importance(grid, zones[::-1], 51), expected)


def test_cells_in_no_zone_take_the_default_level(grid):
    importance = raster_importance(grid, [], default_level=153)
    assert (importance[grid.visitable] == 153).all() and importance[0, 0] == 0


def test_level_counts_count_only_visitable_cells(grid):
    importance = raster_importance(grid, [zone_over_cells(255, (3, 3), (0, 4))], 51)
    assert level_counts(importance, grid.visitable) == {51: 14, 255: 5}


# The built-in non-homogeneous map.


@pytest.fixture(scope="module")
def nonhomogeneous():
    return load_scenario("ypacarai-nonhomogeneous")


def test_builtin_zones_use_the_papers_five_levels():
    levels = {zone.level for zone in load_importance_zones(YPACARAI_IMPORTANCE_ZONES)}
    assert levels <= set(PAPER_LEVELS)


def test_all_five_levels_occur_on_the_rastered_ypacarai_map(nonhomogeneous):
    counts = level_counts(nonhomogeneous.importance, nonhomogeneous.grid.visitable)
    assert tuple(counts) == PAPER_LEVELS
    assert sum(counts.values()) == nonhomogeneous.grid.n_visitable


def test_ypacarai_is_most_important_in_the_south_and_least_in_the_north(nonhomogeneous):
    importance = nonhomogeneous.importance.astype(float)
    water = nonhomogeneous.grid.visitable
    rows = np.flatnonzero(water.any(axis=1))
    third = len(rows) // 3
    north, south = rows[:third], rows[-third:]
    assert importance[north][water[north]].mean() < importance[south][water[south]].mean()
    top_rows, _ = np.nonzero(importance == 255)
    assert top_rows.min() > rows[len(rows) // 2]  # every 255 cell is in the southern half
    assert (importance[north][water[north]] == 51).mean() > 0.8


def test_homogeneous_and_nonhomogeneous_ypacarai_share_one_grid(nonhomogeneous):
    homogeneous = load_scenario("ypacarai-homogeneous")
    assert homogeneous.homogeneous and not nonhomogeneous.homogeneous
    np.testing.assert_array_equal(homogeneous.grid.visitable, nonhomogeneous.grid.visitable)
    assert homogeneous.grid.georef == nonhomogeneous.grid.georef
