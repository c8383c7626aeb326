"""The synthetic water field: smooth, deterministic, and richer where importance is high."""

from __future__ import annotations

import itertools
import random
import statistics

import pytest

from asv_agent.sim.geo import LocalFrame
from asv_agent.sim.water_field import WaterField
from tests.sim.sim_helpers import HOME


def test_field_is_a_deterministic_function_of_seed_and_position(scenario):
    a, b = WaterField(seed=3, scenario=scenario), WaterField(seed=3, scenario=scenario)
    other = WaterField(seed=4, scenario=scenario)
    point = scenario.grid.georef.cell_centre_latlon(2, 3)
    assert a.true_sample(*point) == b.true_sample(*point)
    assert a.true_sample(*point) != other.true_sample(*point)


def test_field_is_smooth_over_a_few_metres():
    field = WaterField(seed=1, reference_deg=HOME)
    frame = LocalFrame(*HOME)
    for east in range(-3000, 3000, 500):
        here = field.pollution(*frame.to_geodetic(east, 0))
        there = field.pollution(*frame.to_geodetic(east + 5, 0))
        assert abs(here - there) < 0.01


def test_important_zones_read_more_polluted_and_more_varied(scenario):
    # Importance rises from column 0 (0) to column 4 (255); compare the two edge columns.
    georef = scenario.grid.georef
    rng = random.Random(0)
    low, high = [], []
    for seed in range(10):
        field = WaterField(seed=seed, scenario=scenario)
        for _ in range(20):
            row = rng.uniform(0.5, 3.5)
            low.append(field.pollution(*_latlon(georef, row, 0.5)))
            high.append(field.pollution(*_latlon(georef, row, 4.5)))
    assert statistics.mean(high) > 2 * statistics.mean(low)
    assert statistics.pstdev(high) > statistics.pstdev(low)


def test_readings_move_with_pollution_in_the_documented_directions(scenario):
    field = WaterField(seed=2, scenario=scenario)
    rng = random.Random(1)
    points = [
        _latlon(scenario.grid.georef, rng.uniform(0, 4), rng.uniform(0, 5)) for _ in range(50)
    ]
    samples = sorted(
        ((field.pollution(*p), field.true_sample(*p)) for p in points), key=lambda s: s[0]
    )
    for (p_low, low), (p_high, high) in itertools.pairwise(samples):
        if p_high - p_low < 1e-9:
            continue
        assert high.ph > low.ph and high.cond_us_cm > low.cond_us_cm
        assert high.do_mg_l < low.do_mg_l and high.orp_mv < low.orp_mv


def test_measurements_are_noisy_around_the_true_value_and_seeded():
    field = WaterField(seed=0, reference_deg=HOME)
    truth = field.true_sample(*HOME)
    readings = [field.measure(*HOME, random.Random(i)) for i in range(200)]
    assert statistics.mean(r.ph for r in readings) == pytest.approx(truth.ph, abs=0.01)
    assert len({r.ph for r in readings}) > 100
    assert field.measure(*HOME, random.Random(5)) == field.measure(*HOME, random.Random(5))


def _latlon(georef, row: float, col: float):
    easting = georef.origin_easting_m + col * georef.cell_size_m
    northing = georef.origin_northing_m - row * georef.cell_size_m
    return georef.unproject(easting, northing)
