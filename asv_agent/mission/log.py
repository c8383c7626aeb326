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
    """Appends events to a JSONL file. Each `write` is on disk when it returns."""

    def __init__(self, path: str | Path, clock: MissionClock, fsync: bool = True) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._clock = clock
        self._fsync = fsync
        self._seq = _last_seq(self.path) + 1 if self.path.exists() else 0
        # Line-at-a-time appends: O_APPEND keeps each write at the end even after a restart.
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - held open
        if self._file.tell() > 0 and not _ends_with_newline(self.path):
            self._file.write("\n")  # close a torn line so that the next event stands alone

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
        self._file.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._seq += 1
        return record

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
            self._file.close()


@dataclass
class MissionLogContents:
    records: list[dict[str, Any]]
    problems: list[str] = field(default_factory=list)  # torn or unreadable lines, skipped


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
    return contents


def _last_seq(path: Path) -> int:
    records = read_mission_log(path).records
    return max((int(r.get("seq", -1)) for r in records), default=-1)


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as file:
        file.seek(-1, os.SEEK_END)
        return file.read(1) == b"\n"
