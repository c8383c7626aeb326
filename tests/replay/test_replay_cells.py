"""GPS fixes → cells entered: margins, duplicates, gaps filled by lines or by legal paths."""

import itertools

import numpy as np
import pytest

from asv_agent.replay.cells import entered_cells, line_cells
from tests.conftest import make_scenario

OPEN_LAKE = make_scenario(np.ones((6, 8), dtype=bool), name="open")
SIZE = OPEN_LAKE.grid.georef.cell_size_m


def fixes_at(scenario, points):
    """WGS84 fixes at (row, col) positions in cells (fractions: 0.5 is the centre)."""
    georef = scenario.grid.georef
    east = [georef.origin_easting_m + c * georef.cell_size_m for _, c in points]
    north = [georef.origin_northing_m - r * georef.cell_size_m for r, _ in points]
    lat, lon = georef.unproject(np.array(east), np.array(north))
    return np.atleast_1d(lat), np.atleast_1d(lon)


def cells_of(scenario, points, **kwargs):
    entered = entered_cells(scenario, *fixes_at(scenario, points), **kwargs)
    n_cols = scenario.grid.shape[1]
    return [divmod(int(c), n_cols) for c in entered.cells], entered


def test_many_fixes_in_one_cell_are_one_visit():
    cells, entered = cells_of(OPEN_LAKE, [(2.5, 2.5), (2.4, 2.6), (2.5, 2.7), (2.5, 3.5)])
    assert cells == [(2, 2), (2, 3)]
    assert entered.fix_index.tolist() == [0, 3]


def test_gps_noise_across_an_edge_does_not_enter_the_cells_beyond_it():
    # Along row 2's southern edge, each fix 20 m to one side of it or the other, then to the
    # centre of (2, 5).
    across = [(3.0 + (-1) ** k * 20.0 / SIZE, 1.5 + k * 0.7) for k in range(5)]
    cells, _ = cells_of(OPEN_LAKE, [(2.5, 0.5), *across, (2.5, 5.5)])
    assert cells == [(2, 0), (2, 1), (2, 2), (2, 3), (2, 4), (2, 5)]


def test_a_diagonal_move_across_a_corner_enters_only_the_diagonal_cell():
    # From (1, 1) to (2, 2) through a point 5 m beside their shared corner, in (1, 2).
    beside = (2.0 - 5.0 / SIZE, 2.0 + 5.0 / SIZE)
    cells, _ = cells_of(OPEN_LAKE, [(1.5, 1.5), beside, (2.5, 2.5)])
    assert cells == [(1, 1), (2, 2)]


def test_a_zero_margin_counts_every_cell_a_fix_lies_in():
    beside = (2.0 - 5.0 / SIZE, 2.0 + 5.0 / SIZE)
    cells, _ = cells_of(OPEN_LAKE, [(1.5, 1.5), beside, (2.5, 2.5)], entry_margin_m=0.0)
    assert cells == [(1, 1), (1, 2), (2, 2)]


def test_sparse_fixes_are_joined_by_the_cells_of_the_line_between_them():
    cells, entered = cells_of(OPEN_LAKE, [(0.5, 0.5), (0.5, 4.5), (3.5, 7.5)])
    assert cells == [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 5), (2, 6), (3, 7)]
    assert entered.filled == 5 and entered.jumps == 0
    assert entered.fix_index.tolist() == [0, -1, -1, -1, 1, -1, -1, 2]


def test_a_line_across_land_is_replaced_by_a_shortest_legal_path():
    visitable = np.ones((5, 5), dtype=bool)
    visitable[1:4, 2] = False  # a wall with a way round at the top and the bottom
    lake = make_scenario(visitable, name="wall")
    cells, entered = cells_of(lake, [(2.5, 0.5), (2.5, 4.5)])
    assert cells[0] == (2, 0) and cells[-1] == (2, 4) and entered.jumps == 0
    assert all(visitable[c] for c in cells)
    for a, b in itertools.pairwise(cells):
        assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1


def test_two_waters_with_no_legal_path_between_them_keep_the_jump():
    visitable = np.ones((3, 5), dtype=bool)
    visitable[:, 2] = False
    lake = make_scenario(visitable, name="two ponds")
    cells, entered = cells_of(lake, [(1.5, 0.5), (1.5, 4.5)])
    assert cells == [(1, 0), (1, 4)] and entered.jumps == 1


def test_fixes_off_the_grid_or_on_land_are_skipped():
    visitable = np.ones((4, 4), dtype=bool)
    visitable[0, 0] = False
    lake = make_scenario(visitable, name="corner")
    cells, entered = cells_of(lake, [(-1.5, 0.5), (0.5, 0.5), (1.5, 1.5), (1.5, 9.5)])
    assert cells == [(1, 1)] and entered.skipped_fixes == 3


@pytest.mark.parametrize("target", [(0, 5), (5, 0), (3, 3), (-2, 7), (4, -1), (0, 0)])
def test_a_line_is_8_connected_and_as_long_as_the_chebyshev_distance(target):
    line = line_cells((0, 0), target)
    assert len(line) == max(abs(target[0]), abs(target[1]))
    assert (line[-1] if line else (0, 0)) == target
    for a, b in itertools.pairwise([(0, 0), *line]):
        assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1
