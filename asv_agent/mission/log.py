"""The mission log: JSONL, append-only, one event per line, flushed (and fsynced) per event.

It is the record of a mission that replay checks and resume continues from. Every line carries
the schema version `v`, a sequence number, the event name and its time stamps; the fields of
each event are documented in docs/mission-log.md. A torn last line (a power cut mid-write) is
reported and skipped by the reader, never a crash.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from asv_agent.errors import InputError
from asv_agent.mission.clock import MissionClock

SCHEMA_VERSION = 1


class MissionLog:
    """Appends events to a JSONL file. Each `write` is on disk when it returns.

    When the disk is full (or the file cannot be written), events are kept in memory, in
    order, and `healthy` turns False; the next successful write puts them all on disk. The
    daemon holds the boat meanwhile, so nothing that happened is lost.
    """

    def __init__(self, path: str | Path, clock: MissionClock, fsync: bool = True) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._clock = clock
        self._fsync = fsync
        self._seq = _last_seq(self.path) + 1 if self.path.exists() else 0
        # O_APPEND: every write lands at the end, even after a restart or a torn line.
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o640)
        self._pending: list[bytes] = []
        self._unsynced = False  # written, but fsync has not yet succeeded
        self.last_error: OSError | None = None
        if self.path.stat().st_size > 0 and not _ends_with_newline(self.path):
            self._pending.append(b"\n")  # close a torn line so that the next event stands alone

    @property
    def healthy(self) -> bool:
        """False while events wait in memory because the file could not be written."""
        return not self._pending and not self._unsynced

    def write(self, event: str, **fields: Any) -> dict[str, Any]:
        stamp = self._clock.stamp()
        record = {
            "v": SCHEMA_VERSION,
            "seq": self._seq,
            "event": event,
            "mono_s": round(stamp.monotonic_s, 6),
            "time_unix_s": stamp.unix_s,
            "time_source": stamp.source,
            **fields,
        }
        line = json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n"
        self._seq += 1
        self._pending.append(line.encode())
        self.flush()
        return record

    def flush(self) -> bool:
        """Write what waits in memory; True when everything is on disk."""
        try:
            while self._pending:
                data = self._pending[0]
                written = os.write(self._fd, data)
                if written < len(data):
                    # A short write (disk full): the torn part is closed by a newline and the
                    # whole event written again, so that a reader skips the torn line.
                    self._pending[0] = b"\n" + data
                    raise OSError(28, "short write: no space left on device")
                self._pending.pop(0)
                self._unsynced = self._fsync
            if self._unsynced:
                os.fsync(self._fd)  # a failed fsync is retried, the data is not written twice
                self._unsynced = False
        except OSError as error:
            self.last_error = error
            return False
        self.last_error = None
        return True

    def close(self) -> None:
        if self._fd >= 0:
            self.flush()
            os.close(self._fd)
            self._fd = -1


@dataclass
class MissionLogContents:
    records: list[dict[str, Any]]
    problems: list[str] = field(default_factory=list)  # torn or unreadable lines, skipped
    lines: list[int] = field(default_factory=list)  # the line (from 1) of each of `records`


def read_mission_log(path: str | Path) -> MissionLogContents:
    """All readable events of a log. A torn last line is reported in `problems`; a bad line in
    the middle, or a newer schema, is an input error naming the file and the line."""
    path = Path(path)
    try:
        lines = path.read_bytes().split(b"\n")
    except OSError as error:
        raise InputError(str(path), f"cannot read the mission log ({error.strerror})") from None
    contents = MissionLogContents(records=[])
    last_index = max((i for i, line in enumerate(lines) if line.strip()), default=-1)
    for index, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            if not isinstance(record, dict) or "event" not in record or "v" not in record:
                raise ValueError("not a mission-log event")
        except (ValueError, UnicodeDecodeError) as error:
            if index == last_index or not line.endswith(b"}"):
                contents.problems.append(f"line {index + 1}: torn event skipped ({error})")
                continue
            problem = f"not a mission-log event ({error})"
            raise InputError(str(path), problem, f"line {index + 1}") from None
        if record["v"] > SCHEMA_VERSION:
            raise InputError(
                str(path),
                f"schema version {record['v']} is newer than this asv-agent ({SCHEMA_VERSION})",
                f"line {index + 1}",
            )
        contents.records.append(record)
        contents.lines.append(index + 1)
    return contents


def _last_seq(path: Path) -> int:
    records = read_mission_log(path).records
    return max((int(r.get("seq", -1)) for r in records), default=-1)


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as file:
        file.seek(-1, os.SEEK_END)
        return file.read(1) == b"\n"
