"""Plain CSV grids, for maps prepared elsewhere: a 0/1 visitability matrix, a 0…255 importance one.

Row 0 of the file is the northern edge and column 0 the western edge, as in the SPEC. Values are
separated by commas, or by blanks when a file has no comma (as `numpy.savetxt` writes them).
Blank lines and lines starting with `#` are skipped. A CSV carries no georeference: the caller
supplies one (see `asv_agent.lake.catalog.load_csv_scenario` for the default).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from asv_agent.errors import InputError
from asv_agent.lake.grid import Georeference, LakeGrid


def load_grid_csv(path: str | Path, georef: Georeference) -> LakeGrid:
    """Read a 0/1 CSV (1 = visitable) into a `LakeGrid` placed by `georef`."""
    source = str(path)
    matrix = _read_integer_matrix(path, 0, 1, "a grid cell is 0 (not visitable) or 1 (visitable)")
    if not matrix.any():
        raise InputError(source, "no cell is visitable (every value is 0)")
    return LakeGrid(georef, matrix.astype(bool))


def load_importance_csv(path: str | Path, grid: LakeGrid) -> np.ndarray:
    """Read a 0…255 importance CSV of the grid's shape into a uint8 map (0 off the water)."""
    source = str(path)
    matrix = _read_integer_matrix(path, 0, 255, "importance is an integer 0…255")
    if matrix.shape != grid.shape:
        problem = (
            f"has {matrix.shape[0]} rows × {matrix.shape[1]} columns, but the grid has "
            f"{grid.shape[0]} × {grid.shape[1]}"
        )
        raise InputError(source, problem)
    importance = np.where(grid.visitable, matrix, 0).astype(np.uint8)
    if not importance.any():
        raise InputError(source, "importance is 0 on every visitable cell")
    return importance


def _read_integer_matrix(path: str | Path, low: int, high: int, rule: str) -> np.ndarray:
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except OSError as error:
        raise InputError(source, f"cannot read the file ({error.strerror or error})") from None
    except UnicodeDecodeError:
        raise InputError(source, "not UTF-8 text") from None
    rows: list[list[int]] = []
    first_line = 0
    for line_number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        tokens = stripped.split(",") if "," in stripped else stripped.split()
        values = []
        for column, token in enumerate(tokens, start=1):
            value = _integer(token, low, high)
            if value is None:
                shown = f"value {token.strip()!r}" if token.strip() else "an empty value"
                field = f"line {line_number}, column {column}"
                raise InputError(source, f"{shown} is not allowed: {rule}", field)
            values.append(value)
        if rows and len(values) != len(rows[0]):
            problem = f"has {len(values)} values, but line {first_line} has {len(rows[0])}"
            raise InputError(source, problem, f"line {line_number}")
        first_line = first_line or line_number
        rows.append(values)
    if not rows:
        raise InputError(source, "has no rows of values")
    return np.array(rows, dtype=np.int64)


def _integer(token: str, low: int, high: int) -> int | None:
    """The integer a token spells, if it is one within low…high; None otherwise."""
    try:
        value = float(token)
    except ValueError:
        return None
    # Integral floats such as "1.0" or "2.550000e+02" are what numpy.savetxt writes by default.
    if not math.isfinite(value) or value != int(value) or not low <= value <= high:
        return None
    return int(value)
