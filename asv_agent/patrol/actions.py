"""The 8 actions in the SPEC's order, and the legality of moves on a grid.

Cells are addressed by their flat index `row * n_cols + col` inside the model; (row, col) pairs
appear only at the edges.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    N = 0
    S = 1
    E = 2
    W = 3
    NE = 4
    NW = 5
    SE = 6
    SW = 7


N_ACTIONS = len(Action)

# (d_row, d_col) of each action: N = row − 1, E = col + 1.
ACTION_OFFSETS = np.array(
    [(-1, 0), (1, 0), (0, 1), (0, -1), (-1, 1), (-1, -1), (1, 1), (1, -1)], dtype=np.int64
)


def transition_tables(visitable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every flat cell and action: the cell the agent ends on, and whether the move is legal.

    An illegal move (off the grid or onto a non-visitable cell) leaves the agent where it is,
    so `next_cell[c, a] == c` wherever `legal[c, a]` is False.
    """
    n_rows, n_cols = visitable.shape
    rows, cols = np.divmod(np.arange(n_rows * n_cols), n_cols)
    target_rows = rows[:, None] + ACTION_OFFSETS[:, 0]
    target_cols = cols[:, None] + ACTION_OFFSETS[:, 1]
    inside = (
        (target_rows >= 0) & (target_rows < n_rows) & (target_cols >= 0) & (target_cols < n_cols)
    )
    target = np.where(inside, target_rows * n_cols + target_cols, 0)
    legal = inside & visitable.ravel()[target] & visitable.ravel()[:, None]
    next_cell = np.where(legal, target, np.arange(n_rows * n_cols)[:, None])
    return next_cell.astype(np.intp), legal


def to_flat(row: int, col: int, n_cols: int) -> int:
    return row * n_cols + col


def to_row_col(cell: int, n_cols: int) -> tuple[int, int]:
    row, col = divmod(int(cell), n_cols)
    return row, col
