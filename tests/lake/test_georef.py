"""The georeference: exact positions, and grid lengths that are UTM metres (scale factor k).

The geodesic reference is pyproj's `Geod.inv` on the WGS84 ellipsoid (Karney's algorithm,
accurate to nanometres). The grid is the built-in Ypacaraí lattice, extended to 40 × 40 cells
(23 km) so that pairs of cell centres about 20 km apart fit in every direction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import Geod

from asv_agent.lake.grid import Georeference, utm_epsg_for

GEOD = Geod(ellps="WGS84")
# North-west corner of the built-in grid (EPSG:32721, central meridian 57° W).
YPACARAI = Georeference(epsg=32721, origin_easting_m=459_940.0, origin_northing_m=7_208_240.0)
N_CELLS = 40


def geodesic_m(lat1, lon1, lat2, lon2) -> float:
    return GEOD.inv(lon1, lat1, lon2, lat2)[2]


def test_ypacarai_is_in_utm_zone_21_south():
    assert utm_epsg_for(-25.30, -57.35) == 32721
    assert utm_epsg_for(40.4, -3.7) == 32630  # Madrid, for the northern hemisphere


def test_latlon_round_trips_through_the_projection_within_a_millimetre():
    rng = np.random.default_rng(3)
    lat = rng.uniform(-25.45, -25.15, 200)
    lon = rng.uniform(-57.45, -57.25, 200)
    back_lat, back_lon = YPACARAI.unproject(*YPACARAI.project(lat, lon))
    errors = GEOD.inv(lon, lat, back_lon, back_lat)[2]
    assert np.max(errors) < 1e-3


def test_every_cell_centre_maps_back_to_its_own_cell():
    row, col = np.indices((N_CELLS, N_CELLS))
    lat, lon = YPACARAI.cell_centre_latlon(row, col)
    back_row, back_col = YPACARAI.cell_of_latlon(lat, lon)
    np.testing.assert_array_equal(back_row, row)
    np.testing.assert_array_equal(back_col, col)


def test_points_near_a_cell_edge_fall_on_the_right_side_of_it():
    # 10 cm either side of the edge between columns 4 and 5 of row 7, on the ground.
    lat, lon = YPACARAI.unproject(
        YPACARAI.origin_easting_m + 5 * 580.0, YPACARAI.origin_northing_m - 7.5 * 580.0
    )
    west_lon, west_lat, _ = GEOD.fwd(lon, lat, 270.0, 0.1)
    east_lon, east_lat, _ = GEOD.fwd(lon, lat, 90.0, 0.1)
    assert YPACARAI.cell_of_latlon(west_lat, west_lon) == (7, 4)
    assert YPACARAI.cell_of_latlon(east_lat, east_lon) == (7, 5)


def test_scale_factor_is_the_textbook_transverse_mercator_one():
    # Snyder, Map Projections: A Working Manual (1987): the ellipsoidal series, to order A⁴.
    f, k0, lon0 = 1 / 298.257223563, 0.9996, -57.0  # WGS84 flattening, UTM zone 21
    e2 = f * (2 - f)
    ep2 = e2 / (1 - e2)
    for lat, lon in [(-25.30, -57.35), (-25.24, -57.40), (-25.37, -57.28)]:
        phi = math.radians(lat)
        t, c = math.tan(phi) ** 2, ep2 * math.cos(phi) ** 2
        big_a = math.radians(lon - lon0) * math.cos(phi)
        k = k0 * (
            1 + (1 + c) * big_a**2 / 2 + (5 - 4 * t + 42 * c + 13 * c**2 - 28 * ep2) * big_a**4 / 24
        )
        assert YPACARAI.scale_factor(lat, lon) == pytest.approx(k, abs=1e-9)


# Pairs of cells about 20 km apart: east–west, north–south and both diagonals.
PAIRS = [((20, 2), (20, 37)), ((2, 20), (37, 20)), ((3, 3), (27, 27)), ((36, 3), (12, 27))]


@pytest.mark.parametrize(("start", "end"), PAIRS)
def test_grid_length_over_the_scale_factor_is_the_geodesic_within_1_m_across_20_km(start, end):
    (r1, c1), (r2, c2) = start, end
    grid_m = math.hypot(r2 - r1, c2 - c1) * YPACARAI.cell_size_m
    assert 19_500 < grid_m < 20_500
    lat1, lon1 = YPACARAI.cell_centre_latlon(r1, c1)
    lat2, lon2 = YPACARAI.cell_centre_latlon(r2, c2)
    mid_lat, mid_lon = YPACARAI.cell_centre_latlon((r1 + r2) / 2, (c1 + c2) / 2)
    # k along the segment by Simpson's rule (k varies smoothly, quadratically with easting).
    k1, km, k2 = (
        YPACARAI.scale_factor(*p) for p in [(lat1, lon1), (mid_lat, mid_lon), (lat2, lon2)]
    )
    k = (k1 + 4 * km + k2) / 6
    assert abs(grid_m / k - geodesic_m(lat1, lon1, lat2, lon2)) < 1.0


def test_uncorrected_utm_metres_near_ypacarai_are_too_short_by_several_metres_over_20_km():
    # The reason the grid documents its lengths as UTM metres: at 35 km west of the central
    # meridian k ≈ 0.99962, so 20 km on the grid is ~7.7 m more on the water.
    (r1, c1), (r2, c2) = PAIRS[0]
    grid_m = (c2 - c1) * YPACARAI.cell_size_m
    ground_m = geodesic_m(
        *YPACARAI.cell_centre_latlon(r1, c1), *YPACARAI.cell_centre_latlon(r2, c2)
    )
    assert 5.0 < ground_m - grid_m < 10.0


def test_north_west_corner_constructor_puts_the_corner_at_the_point():
    georef = Georeference.at_north_west_corner(-25.24, -57.40, cell_size_m=500.0)
    assert georef.epsg == 32721
    lat, lon = georef.unproject(georef.origin_easting_m, georef.origin_northing_m)
    assert geodesic_m(lat, lon, -25.24, -57.40) < 1e-3
    assert georef.cell_of_latlon(-25.2401, -57.3999) == (0, 0)
