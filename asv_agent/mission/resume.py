"""Resume after a crash or a reboot: the unfinished mission, rebuilt from its log.

The visit history is event-sourced: the `visit` events of the mission log, replayed through
`VisitHistory.reset/apply`, give back exactly the history the daemon had. A mission is
finished once its log holds `budget_done`; a log without it (killed, rebooted, stopped by
SIGTERM) is carried on, with the same mission id, log file and sample database, provided it
was flown on the same scenario with the same policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import structlog

from asv_agent.errors import InputError
from asv_agent.lake.scenario import Scenario
from asv_agent.mission.log import read_mission_log

_log = structlog.get_logger("asv_agent.resume")


@dataclass(frozen=True)
class UnfinishedMission:
    mission_id: str
    log_path: Path
    cells: list[int]  # flat cells of the visits in order, the start first
    problems: list[str]  # e.g. a torn last line that was skipped

    @property
    def steps_done(self) -> int:
        return len(self.cells) - 1


def find_unfinished(missions_dir: Path, scenario: Scenario, policy_name: str):
    """The newest mission log that is not finished, if it matches the scenario and policy.

    A log that cannot be read back (a bad line in the middle, visits that make no sense) is
    not carried on: it is reported at error level, left as it is for a person to look at, and
    a new mission begins.
    """
    logs = sorted(missions_dir.glob("*.jsonl"), key=lambda p: p.stat().st_mtime, reverse=True)
    for path in logs[:1]:  # only the last mission is carried on
        try:
            return _unfinished(path, scenario, policy_name)
        except InputError as error:
            _log.error(
                "resume.unreadable_log",
                path=str(path),
                problem=error.message,
                action="not resumed: a new mission starts, the log is left untouched",
            )
            return None
    return None


def _unfinished(path: Path, scenario: Scenario, policy_name: str) -> UnfinishedMission | None:
    contents = read_mission_log(path)
    records = contents.records
    starts = [r for r in records if r["event"] == "start"]
    if not starts or any(r["event"] == "budget_done" for r in records):
        return None
    first = starts[0]
    if first.get("scenario_hash") != scenario.hash or first.get("policy") != policy_name:
        _log.warning(
            "resume.different_mission",
            path=str(path),
            scenario_hash=first.get("scenario_hash"),
            policy=first.get("policy"),
        )
        return None
    cells = _visited_cells(records, scenario, str(path))
    if not cells:
        return None
    mission_id = first.get("mission_id")
    if not isinstance(mission_id, str) or not mission_id:
        raise InputError(str(path), "the start event has no mission_id", "mission_id")
    return UnfinishedMission(mission_id, path, cells, contents.problems)


def _visited_cells(records: list[dict], scenario: Scenario, source: str) -> list[int]:
    """The flat cells of the visit events, which must be steps 0, 1, 2, … each on a visitable
    cell of the grid: anything else would rebuild a history the mission never had."""
    grid = scenario.grid
    cells = []
    for record in records:
        if record["event"] != "visit":
            continue
        where = f"seq {record.get('seq')}"
        cell, step = record.get("cell"), record.get("step")
        if step != len(cells):
            raise InputError(source, f"visit of step {step!r} where {len(cells)} was due", where)
        if (
            not isinstance(cell, list)
            or len(cell) != 2
            or not all(isinstance(i, int) and not isinstance(i, bool) for i in cell)
            or not grid.is_visitable(cell[0], cell[1])
        ):
            raise InputError(source, f"visit to {cell!r}, not a visitable cell of the grid", where)
        cells.append(cell[0] * grid.shape[1] + cell[1])
    return cells
