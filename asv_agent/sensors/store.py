"""The sample store: SQLite in WAL mode, each sample durable before the boat moves on.

A sample is one reading of one sensor at one step of one mission. (mission_id, step, sensor) is
the primary key, so a daemon that resumes after a crash and samples the same step again adds
nothing twice; a sample already committed is never lost.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Iterator
from dataclasses import astuple, dataclass, fields
from pathlib import Path

from asv_agent.errors import InputError

SCHEMA = """
CREATE TABLE IF NOT EXISTS samples (
    mission_id   TEXT    NOT NULL,
    step         INTEGER NOT NULL,
    sensor       TEXT    NOT NULL,
    value        REAL,
    lat_deg      REAL    NOT NULL,
    lon_deg      REAL    NOT NULL,
    row          INTEGER NOT NULL,
    col          INTEGER NOT NULL,
    time_unix_s  REAL,
    time_source  TEXT    NOT NULL,
    mono_s       REAL    NOT NULL,
    PRIMARY KEY (mission_id, step, sensor)
)
"""


@dataclass(frozen=True)
class Sample:
    mission_id: str
    step: int
    sensor: str
    value: float | None  # None when the sensor sent a non-finite number
    lat_deg: float
    lon_deg: float
    row: int
    col: int
    time_unix_s: float | None  # system or GPS time; None while no clock is known
    time_source: str  # "system", "gps", "system-unsynchronised" or "none" (mission/clock.py)
    mono_s: float


COLUMNS = tuple(f.name for f in fields(Sample))


class StoreFull(Exception):
    """The disk under the data directory is full (or the database cannot grow)."""


def open_existing(path: str | Path) -> SampleStore:
    """Open a store that must already exist (for reading it): InputError if it does not."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "no samples database here")
    return SampleStore(path)


class SampleStore:
    def __init__(self, path: str | Path) -> None:
        """Open (or create) the store; InputError naming the file if SQLite cannot, e.g. when
        the file is not a database or the disk is already full."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, isolation_level=None)
        try:
            self._db.execute("PRAGMA journal_mode=WAL")
            # FULL: a commit survives a power cut, not only a crash of the process.
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute(SCHEMA)
        except sqlite3.DatabaseError as error:
            self._db.close()
            problem = f"cannot open the samples database ({error})"
            raise InputError(str(self.path), problem) from None

    def add(self, samples: Iterable[Sample]) -> int:
        """Commit samples in one transaction; returns how many were new."""
        rows = [astuple(s) for s in samples]
        placeholders = ", ".join("?" for _ in COLUMNS)
        try:
            self._db.execute("BEGIN IMMEDIATE")
            before = self._db.total_changes
            self._db.executemany(
                f"INSERT OR IGNORE INTO samples ({', '.join(COLUMNS)}) VALUES ({placeholders})",
                rows,
            )
            added = self._db.total_changes - before
            self._db.execute("COMMIT")
        except sqlite3.OperationalError as error:
            if self._db.in_transaction:
                self._db.execute("ROLLBACK")
            if "full" in str(error).lower() or "disk" in str(error).lower():
                raise StoreFull(str(error)) from error
            raise
        return added

    def samples(self, mission_id: str | None = None) -> list[Sample]:
        return list(self.iter_samples(mission_id))

    def iter_samples(self, mission_id: str | None = None) -> Iterator[Sample]:
        query = f"SELECT {', '.join(COLUMNS)} FROM samples"
        args: tuple = ()
        if mission_id is not None:
            query += " WHERE mission_id = ?"
            args = (mission_id,)
        for row in self._db.execute(query + " ORDER BY mission_id, step, sensor", args):
            yield Sample(*row)

    def close(self) -> None:
        self._db.close()
