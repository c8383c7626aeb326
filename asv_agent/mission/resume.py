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
    """The newest mission log that is not finished, if it matches the scenario and policy."""
    logs = sorted(missions_dir.glob("*.jsonl"), key=lambda p: p.stat().st_mtime, reverse=True)
    for path in logs[:1]:  # only the last mission is carried on
        try:
            contents = read_mission_log(path)
        except InputError as error:
            _log.warning("resume.unreadable_log", path=str(path), problem=error.message)
            return None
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
        n_cols = scenario.grid.shape[1]
        cells = [r["cell"][0] * n_cols + r["cell"][1] for r in records if r["event"] == "visit"]
        if not cells:
            return None
        return UnfinishedMission(first["mission_id"], path, cells, contents.problems)
    return None
