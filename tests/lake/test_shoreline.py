"""Shoreline → grid: the visitability rule, the grid's alignment, and the built-in Ypacaraí lake."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pyproj import Geod
from shapely.geometry import Polygon

from asv_agent.errors import InputError
from asv_agent.lake.catalog import YPACARAI_SHORELINE
from asv_agent.lake.grid import Georeference
from asv_agent.lake.shoreline import grid_from_shoreline, load_shoreline

CELL_M = 580.0
# A lattice-aligned frame in UTM 21S near the lake, to draw test lakes in metres.
FRAME = Georeference(32721, 460_000.0 - 460_000.0 % CELL_M, 7_200_000.0 - 7_200_000.0 % CELL_M)


def lake_in_metres(exterior, holes=()) -> Polygon:
    """A lon/lat polygon whose vertices are (east, north) offsets in metres from FRAME's origin."""

    def to_lonlat(ring):
        e0, n0 = FRAME.origin_easting_m, FRAME.origin_northing_m
        lat, lon = FRAME.unproject([e0 + x for x, _ in ring], [n0 + y for _, y in ring])
        return list(zip(lon, lat, strict=True))

    return Polygon(to_lonlat(exterior), [to_lonlat(h) for h in holes])


def square(west, south, east, north):
    return [(west, south), (east, south), (east, north), (west, north)]


RECTANGLE = square(0.0, 0.0, 10 * CELL_M, 6 * CELL_M)  # exactly 10 × 6 cells of the lattice


def test_a_lattice_aligned_rectangle_rasters_to_exactly_its_cells():
    grid = grid_from_shoreline(lake_in_metres(RECTANGLE), CELL_M, shore_margin_m=100.0)
    assert grid.shape == (6, 10)
    assert grid.visitable.all()
    assert grid.georef.origin_easting_m == pytest.approx(FRAME.origin_easting_m, abs=1e-3)
    assert grid.georef.origin_northing_m == pytest.approx(FRAME.origin_northing_m + 6 * CELL_M)


def test_a_cell_is_visitable_only_when_its_centre_is_at_least_the_margin_from_the_shore():
    # Centres of the outer ring of cells are 290 m from the shore, the next ring 870 m, the
    # innermost 1450 m.
    lake = lake_in_metres(RECTANGLE)
    counts = {m: grid_from_shoreline(lake, CELL_M, m).n_visitable for m in (289, 291, 869, 871)}
    assert counts == {289: 60, 291: 8 * 4, 869: 8 * 4, 871: 6 * 2}
    with pytest.raises(InputError, match="no cell centre"):
        grid_from_shoreline(lake, CELL_M, shore_margin_m=1451.0)


def test_the_shore_of_an_island_counts_like_the_outer_shore():
    # An island that covers cell (row 2, col 4) and reaches 200 m into each of its neighbours.
    island_edge = square(4 * CELL_M - 200, 3 * CELL_M - 200, 5 * CELL_M + 200, 4 * CELL_M + 200)
    lake = lake_in_metres(RECTANGLE, holes=[island_edge])
    near = grid_from_shoreline(lake, CELL_M, shore_margin_m=50.0)  # neighbours are 90 m off it
    far = grid_from_shoreline(lake, CELL_M, shore_margin_m=100.0)
    assert not near.visitable[2, 4] and not far.visitable[2, 4]
    neighbours = [(1, 4), (3, 4), (2, 3), (2, 5)]
    assert all(near.visitable[c] for c in neighbours)
    assert not any(far.visitable[c] for c in neighbours)
    assert near.n_visitable == 59 and far.n_visitable == 55


def test_grid_origin_is_snapped_to_the_cell_lattice_so_small_edits_do_not_shift_it():
    shifted = [(x + 37.0, y - 11.0) for x, y in RECTANGLE]
    grid = grid_from_shoreline(lake_in_metres(shifted), CELL_M, shore_margin_m=0.0)
    assert grid.georef.origin_easting_m % CELL_M == pytest.approx(0.0, abs=1e-6)
    assert grid.georef.origin_northing_m % CELL_M == pytest.approx(0.0, abs=1e-6)
    assert grid.shape == (7, 11)  # the shifted lake straddles one more row and column
    west, south, east, north = grid.bounds_xy
    e0, n0 = FRAME.origin_easting_m, FRAME.origin_northing_m
    assert west <= e0 + 37.0 and east >= e0 + 10 * CELL_M + 37.0
    assert south <= n0 - 11.0 and north >= n0 + 6 * CELL_M - 11.0


def test_bad_cell_size_or_margin_is_refused_naming_the_field():
    lake = lake_in_metres(RECTANGLE)
    with pytest.raises(InputError, match="cell_size_m"):
        grid_from_shoreline(lake, 0.0)
    with pytest.raises(InputError, match="shore_margin_m"):
        grid_from_shoreline(lake, CELL_M, shore_margin_m=-1.0)


def test_several_features_of_a_shoreline_file_are_merged(tmp_path):
    left, right = (
        square(0, 0, 5 * CELL_M, 6 * CELL_M),
        square(5 * CELL_M, 0, 10 * CELL_M, 6 * CELL_M),
    )
    features = [
        {"type": "Feature", "properties": {}, "geometry": lake_in_metres(p).__geo_interface__}
        for p in (left, right)
    ]
    path = tmp_path / "two.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    merged = load_shoreline(path)
    assert grid_from_shoreline(merged, CELL_M, 100.0).n_visitable == 60


# The built-in lake.


@pytest.fixture(scope="module")
def ypacarai():
    return load_shoreline(YPACARAI_SHORELINE)


def test_builtin_shoreline_rasters_to_about_the_papers_25_by_19_grid_of_179_cells(ypacarai):
    grid = grid_from_shoreline(ypacarai, 580.0)
    rows, cols = grid.shape
    assert abs(rows - 25) <= 2 and abs(cols - 19) <= 2
    assert abs(grid.n_visitable - 179) <= 15


def test_builtin_shoreline_is_about_60_km2_and_longer_north_south_than_east_west(ypacarai):
    area_m2, _ = Geod(ellps="WGS84").geometry_area_perimeter(ypacarai)
    assert 55e6 < abs(area_m2) < 70e6
    grid = grid_from_shoreline(ypacarai, 580.0)
    rows_with_water = np.flatnonzero(grid.visitable.any(axis=1))
    widest_row = grid.visitable.sum(axis=1).max()
    assert rows_with_water.size > 2 * widest_row


def test_builtin_shoreline_lies_between_aregua_san_bernardino_and_ypacarai_city(ypacarai):
    def water_lons_at(lat):
        line = Polygon([(-57.6, lat - 1e-4), (-57.0, lat - 1e-4), (-57.0, lat), (-57.6, lat)])
        west, _, east, _ = ypacarai.intersection(line).bounds
        return west, east

    aregua, san_bernardino, ypacarai_city = (
        (-25.312, -57.385),
        (-25.310, -57.297),
        (-25.408, -57.289),
    )
    assert water_lons_at(aregua[0])[0] > aregua[1]  # Areguá is on the western shore
    assert water_lons_at(san_bernardino[0])[1] < san_bernardino[1]  # San Bernardino the eastern
    assert ypacarai.bounds[1] > ypacarai_city[0]  # the city of Ypacaraí is to the south


def test_builtin_shoreline_file_says_it_is_approximate():
    properties = json.loads(YPACARAI_SHORELINE.read_text())["features"][0]["properties"]
    assert properties["approximate"] is True
    assert "surveyed shoreline" in properties["note"]
