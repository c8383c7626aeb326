"""CSV grids and importance maps prepared elsewhere, and the scenarios made from them."""

from __future__ import annotations

import numpy as np
import pytest

from asv_agent.errors import InputError
from asv_agent.lake.catalog import default_csv_georeference, load_csv_scenario, load_scenario
from asv_agent.lake.csv_grid import load_grid_csv, load_importance_csv
from asv_agent.lake.grid import Georeference

GEOREF = Georeference(32721, 459_940.0, 7_208_240.0, 580.0)
MASK = np.array([[0, 1, 1, 0], [1, 1, 1, 1], [0, 1, 1, 0]])


def write(tmp_path, text, name="grid.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(loader, path, *args) -> InputError:
    with pytest.raises(InputError) as caught:
        loader(path, *args)
    assert caught.value.source == str(path)
    return caught.value


def test_a_comma_separated_grid_is_read_with_row_0_north(tmp_path):
    path = write(tmp_path, "# a hand-made lake\n0,1,1,0\n1,1,1,1\n\n0, 1, 1, 0\n")
    grid = load_grid_csv(path, GEOREF)
    np.testing.assert_array_equal(grid.visitable, MASK.astype(bool))
    assert grid.georef == GEOREF


def test_a_grid_written_by_numpy_savetxt_is_read(tmp_path):
    path = tmp_path / "grid.csv"
    np.savetxt(path, MASK)  # blank-separated "1.000000000000000000e+00"
    np.testing.assert_array_equal(load_grid_csv(path, GEOREF).visitable, MASK.astype(bool))


def test_a_ragged_csv_is_refused_naming_the_line(tmp_path):
    error = refused(load_grid_csv, write(tmp_path, "0,1,1\n1,1\n0,1,1\n"), GEOREF)
    assert error.field == "line 2"
    assert "2 values" in error.problem and "3" in error.problem


@pytest.mark.parametrize("value", ["2", "-1", "0.5", "x", "nan", ""])
def test_a_grid_value_other_than_0_or_1_is_refused_naming_line_and_column(tmp_path, value):
    error = refused(load_grid_csv, write(tmp_path, f"0,1,1\n1,1,{value}\n"), GEOREF)
    assert error.field == "line 2, column 3"


def test_a_grid_with_no_visitable_cell_is_refused(tmp_path):
    error = refused(load_grid_csv, write(tmp_path, "0,0\n0,0\n"), GEOREF)
    assert "no cell is visitable" in error.problem


def test_an_empty_csv_is_refused(tmp_path):
    assert "no rows" in refused(load_grid_csv, write(tmp_path, "\n# nothing\n"), GEOREF).problem


def test_importance_is_read_and_zeroed_off_the_water(tmp_path):
    grid = load_grid_csv(write(tmp_path, "0,1\n1,1\n"), GEOREF)
    importance = load_importance_csv(write(tmp_path, "9,51\n255,0\n", "imp.csv"), grid)
    assert importance.dtype == np.uint8
    np.testing.assert_array_equal(importance, [[0, 51], [255, 0]])


def test_an_importance_csv_whose_shape_differs_from_the_grid_is_refused(tmp_path):
    grid = load_grid_csv(write(tmp_path, "0,1\n1,1\n"), GEOREF)
    path = write(tmp_path, "51,51,51\n51,51,51\n", "imp.csv")
    error = refused(load_importance_csv, path, grid)
    assert "2 rows × 3 columns" in error.problem and "2 × 2" in error.problem


@pytest.mark.parametrize("value", ["256", "-3", "12.5"])
def test_importance_outside_0_to_255_is_refused(tmp_path, value):
    grid = load_grid_csv(write(tmp_path, "0,1\n1,1\n"), GEOREF)
    error = refused(load_importance_csv, write(tmp_path, f"0,{value}\n1,1\n", "imp.csv"), grid)
    assert error.field == "line 1, column 2"


def test_importance_that_is_zero_on_every_visitable_cell_is_refused(tmp_path):
    grid = load_grid_csv(write(tmp_path, "0,1\n1,1\n"), GEOREF)
    error = refused(load_importance_csv, write(tmp_path, "9,0\n0,0\n", "imp.csv"), grid)
    assert "0 on every visitable cell" in error.problem


def test_a_csv_grid_lies_by_default_on_the_builtin_ypacarai_grid(tmp_path):
    # The built-in scenario written out as CSV comes back as the very same scenario.
    builtin = load_scenario("ypacarai-nonhomogeneous")
    grid_path, importance_path = tmp_path / "grid.csv", tmp_path / "importance.csv"
    np.savetxt(grid_path, builtin.grid.visitable, fmt="%d", delimiter=",")
    np.savetxt(importance_path, builtin.importance, fmt="%d", delimiter=",")
    scenario = load_csv_scenario(grid_path, importance_path)
    assert scenario.name == "grid"
    assert scenario.grid.georef == default_csv_georeference() == builtin.grid.georef
    assert scenario.hash == builtin.hash
    assert scenario.shoreline_lonlat is None


def test_a_csv_scenario_without_importance_is_homogeneous(tmp_path):
    scenario = load_csv_scenario(write(tmp_path, "0,1\n1,1\n"))
    assert scenario.homogeneous and scenario.grid.n_visitable == 3


def test_a_csv_grid_can_be_placed_at_another_corner(tmp_path):
    scenario = load_csv_scenario(write(tmp_path, "1,1\n1,1\n"), origin_latlon=(-25.3, -57.3))
    lat, lon = scenario.grid.corners_latlon()["NW"]
    assert lat == pytest.approx(-25.3, abs=1e-9) and lon == pytest.approx(-57.3, abs=1e-9)
