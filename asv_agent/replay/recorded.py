"""A mission log read back: the events that replay and reports need, checked at the edge.

`load_recorded_mission` reads a log with `read_mission_log` (which reports and skips a torn
last line) and turns its events into a `RecordedMission`: the start events, the visits in
order, every decision with the uploads that walked its ranking, the samples and the reported
positions. An event with a missing or mistyped field is an `InputError` that names the file,
the line and the field. Cells stay (row, col) pairs here, as the log writes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from asv_agent.errors import InputError
from asv_agent.mission.log import read_mission_log
from asv_agent.patrol.actions import N_ACTIONS, Action

Cell = tuple[int, int]  # (row, col)


@dataclass(frozen=True)
class RecordedStart:
    """A `start` event: the first of a mission, or one that resumed it."""

    seq: int
    mission_id: str
    scenario: str
    scenario_hash: str
    policy_name: str  # what the policy calls itself (a model's card name, or a planner's)
    policy_spec: str  # what the config named: a planner name or a model file
    model_card_sha256: str | None
    policy_seed: int
    steps_budget: int | None
    resumed_from_step: int | None
    geofence_margin_m: float
    sensor_names: tuple[str, ...]
    time_unix_s: float | None


@dataclass(frozen=True)
class RecordedVisit:
    seq: int
    step: int
    cell: Cell
    by: str  # "start" or the action name that led there


@dataclass(frozen=True)
class RecordedUpload:
    seq: int
    action: int
    target: Cell
    lat_deg: float
    lon_deg: float
    accepted: bool
    reason: str | None


@dataclass(frozen=True)
class RecordedDecision:
    """A `decision` event and the uploads that walked its ranking (until one was accepted)."""

    index: int  # 0-based, in log order
    seq: int
    step: int
    cell: Cell
    state_sha256: str
    scores: tuple[float | None, ...]  # None for an illegal action (−inf)
    ranking: tuple[int, ...]
    candidates: tuple[int, ...]
    dropped_by_geofence: tuple[int, ...]
    uploads: tuple[RecordedUpload, ...] = ()

    @property
    def chosen(self) -> int | None:
        """The action the boat was sent on: the accepted upload's, or None if all failed."""
        accepted = [u.action for u in self.uploads if u.accepted]
        return accepted[0] if accepted else None


@dataclass(frozen=True)
class RecordedSample:
    seq: int
    step: int
    cell: Cell
    values: dict[str, float | None]
    lat_deg: float | None
    lon_deg: float | None
    time_unix_s: float | None


@dataclass(frozen=True)
class RecordedPosition:
    """A position the autopilot reported (fix, sample or gps_restored event)."""

    seq: int
    step: int
    lat_deg: float
    lon_deg: float
    time_unix_s: float | None


@dataclass(frozen=True)
class RecordedAlert:
    seq: int
    step: int | None
    kind: str
    message: str


TimelineItem = RecordedStart | RecordedVisit | RecordedDecision


@dataclass(frozen=True)
class RecordedMission:
    """Everything replay and the report read from one mission log."""

    source: str
    starts: tuple[RecordedStart, ...]
    timeline: tuple[TimelineItem, ...]  # starts, visits and decisions in log order
    decisions: tuple[RecordedDecision, ...]
    samples: tuple[RecordedSample, ...]
    positions: tuple[RecordedPosition, ...]
    waypoints: tuple[RecordedUpload, ...]  # accepted uploads whose waypoint was reached
    alerts: tuple[RecordedAlert, ...]
    rejections: int
    fallbacks: int
    stop: dict[str, Any] | None  # the stop event, None if the mission never stopped cleanly
    duration_s: float  # monotonic time from each start to its segment's last event, summed
    problems: tuple[str, ...] = ()  # torn lines that were skipped
    visits: tuple[RecordedVisit, ...] = field(default=())  # the final trajectory, by step
    lines: dict[int, int] = field(default_factory=dict)  # seq → its line in the log (the first)

    def where(self, seq: int) -> str:
        """Where the event `seq` is in the log, for an error message: its line if known."""
        return _where(self.lines, seq)

    @property
    def start(self) -> RecordedStart:
        return self.starts[0]

    @property
    def steps(self) -> int:
        return max(len(self.visits) - 1, 0)

    def trajectory(self, n_cols: int) -> list[int]:
        """The visited cells as flat indices, the start first (T + 1 cells)."""
        return [row * n_cols + col for row, col in (v.cell for v in self.visits)]


def load_recorded_mission(path: str | Path) -> RecordedMission:
    """Read and check a mission log (InputError naming the file and line if it is bad)."""
    contents = read_mission_log(path)
    lines: dict[int, int] = {}
    for record, line in zip(contents.records, contents.lines, strict=True):
        seq = record.get("seq")
        if isinstance(seq, int | float):  # a float seq is refused, but still located
            lines.setdefault(seq, line)
    return parse_mission(contents.records, str(path), tuple(contents.problems), lines)


def parse_mission(
    records: list[dict[str, Any]],
    source: str,
    problems: tuple[str, ...] = (),
    lines: dict[int, int] | None = None,
) -> RecordedMission:
    """The `RecordedMission` of a log's events, in the order they were written. `lines` maps
    a seq to its line in the file, for error messages (without it they name the seq)."""
    return _Parser(source, lines or {}).parse(records, problems)


def _where(lines: dict[int, int], seq: int) -> str:
    line = lines.get(seq)
    return f"line {line}" if line is not None else f"event seq {seq}"


class _Parser:
    def __init__(self, source: str, lines: dict[int, int]) -> None:
        self.source = source
        self.lines = lines

    def fail(self, record: dict[str, Any], name: str | None, problem: str) -> InputError:
        where = _where(self.lines, int(record.get("seq", -1)))
        what = record.get("event", "event") if name is None else f"{record.get('event')}.{name}"
        return InputError(self.source, problem, f"{where}: {what}")

    # --------------------------------------------------------------- typed fields

    def get(self, record: dict[str, Any], name: str, kinds: tuple[type, ...], optional=False):
        if name not in record or record[name] is None:
            if optional:
                return None
            raise self.fail(record, name, "missing")
        value = record[name]
        if isinstance(value, bool) and bool not in kinds:
            raise self.fail(record, name, f"expected {kinds[0].__name__}, got {value!r}")
        if not isinstance(value, kinds):
            raise self.fail(record, name, f"expected {kinds[0].__name__}, got {value!r}")
        return value

    def integer(self, record, name, optional=False) -> int | None:
        return self.get(record, name, (int,), optional)

    def number(self, record, name, optional=False) -> float | None:
        value = self.get(record, name, (float, int), optional)
        return None if value is None else float(value)

    def text(self, record, name, optional=False) -> str | None:
        return self.get(record, name, (str,), optional)

    def cell(self, record, name) -> Cell:
        value = self.get(record, name, (list,))
        if len(value) != 2 or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in value
        ):
            raise self.fail(record, name, f"expected [row, col], got {value!r}")
        return int(value[0]), int(value[1])

    def action(self, record, field: str, name: Any = None) -> int:
        """An action by its name (N, S, …, SW): `record[field]`, or `name` found in it."""
        name = record.get(field) if name is None else name
        try:
            return int(Action[name])
        except (KeyError, TypeError):
            raise self.fail(record, field, f"{name!r} is not an action name") from None

    def actions(self, record, field: str) -> tuple[int, ...]:
        names = self.get(record, field, (list,))
        return tuple(self.action(record, field, name) for name in names)

    def ranking(self, record) -> tuple[int, ...]:
        value = self.get(record, "ranking", (list,))
        if sorted(value) != list(range(N_ACTIONS)) or any(isinstance(v, bool) for v in value):
            raise self.fail(record, "ranking", f"is not the {N_ACTIONS} actions in some order")
        return tuple(int(v) for v in value)

    def scores(self, record) -> tuple[float | None, ...]:
        value = self.get(record, "scores", (list,))
        if len(value) != N_ACTIONS or not all(
            v is None or (isinstance(v, int | float) and not isinstance(v, bool)) for v in value
        ):
            raise self.fail(record, "scores", f"expected {N_ACTIONS} numbers or nulls")
        return tuple(None if v is None else float(v) for v in value)

    # --------------------------------------------------------------- events

    def start(self, record) -> RecordedStart:
        config = self.get(record, "config", (dict,))
        mission = config.get("mission") if isinstance(config.get("mission"), dict) else {}
        sensors = config.get("sensors") if isinstance(config.get("sensors"), dict) else {}
        seed = mission.get("policy_seed", 0)
        margin = mission.get("geofence_margin_m", 50.0)
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise self.fail(record, "config.mission.policy_seed", f"expected int, got {seed!r}")
        if not isinstance(margin, int | float) or isinstance(margin, bool):
            raise self.fail(record, "config.mission.geofence_margin_m", f"not a number: {margin!r}")
        policy_name = self.text(record, "policy")
        spec = config.get("policy", policy_name)
        if not isinstance(spec, str):
            raise self.fail(record, "config.policy", f"expected text, got {spec!r}")
        return RecordedStart(
            seq=int(record["seq"]),
            mission_id=self.text(record, "mission_id"),
            scenario=self.text(record, "scenario"),
            scenario_hash=self.text(record, "scenario_hash"),
            policy_name=policy_name,
            policy_spec=spec,
            model_card_sha256=self.text(record, "model_card_sha256", optional=True),
            policy_seed=seed,
            steps_budget=self.integer(record, "steps_budget", optional=True),
            resumed_from_step=self.integer(record, "resumed_from_step", optional=True),
            geofence_margin_m=float(margin),
            sensor_names=tuple(str(n) for n in sensors.get("names", ()) or ()),
            time_unix_s=self.number(record, "time_unix_s", optional=True),
        )

    def decision(self, record, index: int) -> RecordedDecision:
        return RecordedDecision(
            index=index,
            seq=int(record["seq"]),
            step=self.integer(record, "step"),
            cell=self.cell(record, "cell"),
            state_sha256=self.text(record, "state_sha256"),
            scores=self.scores(record),
            ranking=self.ranking(record),
            candidates=self.actions(record, "candidates"),
            dropped_by_geofence=self.actions(record, "dropped_by_geofence"),
        )

    def upload(self, record) -> RecordedUpload:
        return RecordedUpload(
            seq=int(record["seq"]),
            action=self.action(record, "action"),
            target=self.cell(record, "target"),
            lat_deg=self.number(record, "lat_deg"),
            lon_deg=self.number(record, "lon_deg"),
            accepted=self.get(record, "accepted", (bool,)),
            reason=self.text(record, "reason", optional=True),
        )

    def parse(self, records: list[dict[str, Any]], problems: tuple[str, ...]) -> RecordedMission:
        if not records or records[0].get("event") != "start":
            found = "no events" if not records else f"its first event is {records[0]['event']!r}"
            raise InputError(self.source, f"not a mission log with a start event ({found})")
        starts: list[RecordedStart] = []
        timeline: list[TimelineItem] = []
        decisions: list[RecordedDecision] = []
        walks: list[list[RecordedUpload]] = []  # uploads of each decision, in order
        visits: list[RecordedVisit] = []
        samples, positions, waypoints, alerts = [], [], [], []
        rejections = fallbacks = 0
        stop = None
        duration_s, segment_start_s, last_s = 0.0, None, None
        walk_open = False  # the last decision still walks its ranking (no upload accepted yet)
        leg: RecordedUpload | None = None  # the accepted upload the boat is travelling to
        for record in records:
            event = record["event"]
            if not isinstance(record.get("seq"), int):
                raise self.fail(record, "seq", "missing or not an integer")
            mono_s = record.get("mono_s")
            if event == "start":
                if segment_start_s is not None and last_s is not None:
                    duration_s += last_s - segment_start_s
                segment_start_s = mono_s if isinstance(mono_s, int | float) else None
                start = self.start(record)
                if not starts and start.resumed_from_step is not None:
                    problem = (
                        f"resumes from step {start.resumed_from_step} of an earlier log: this "
                        "log alone does not hold the visits before it"
                    )
                    raise self.fail(record, "resumed_from_step", problem)
                if starts and start.scenario_hash != starts[0].scenario_hash:
                    raise self.fail(record, "scenario_hash", "differs from the mission's first")
                if starts and start.policy_spec != starts[0].policy_spec:
                    problem = (
                        f"changes the policy from {starts[0].policy_spec!r} to "
                        f"{start.policy_spec!r}; replay checks one policy per log"
                    )
                    raise self.fail(record, "config.policy", problem)
                starts.append(start)
                timeline.append(start)
                walk_open, leg = False, None
                if start.resumed_from_step is not None:
                    del visits[start.resumed_from_step + 1 :]
            elif event == "visit":
                visit = RecordedVisit(
                    int(record["seq"]),
                    self.integer(record, "step"),
                    self.cell(record, "cell"),
                    str(record.get("by", "")),
                )
                expected = len(visits)
                if visit.step != expected:
                    raise self.fail(record, "step", f"is {visit.step}, expected {expected}")
                visits.append(visit)
                timeline.append(visit)
            elif event == "decision":
                decision = self.decision(record, len(decisions))
                decisions.append(decision)
                walks.append([])
                timeline.append(decision)
                walk_open, leg = True, None
            elif event == "upload":
                upload = self.upload(record)
                if walk_open:
                    walks[-1].append(upload)
                    if upload.accepted:
                        walk_open, leg = False, upload
                elif upload.accepted and leg is not None:
                    leg = upload  # the same leg uploaded again after an interruption
            elif event == "reached":
                if leg is not None:
                    waypoints.append(leg)
                    leg = None
            elif event == "rejection":
                rejections += 1
            elif event == "fallback":
                fallbacks += 1
            elif event == "sample":
                samples.append(self.sample(record))
            elif event == "alert":
                alerts.append(
                    RecordedAlert(
                        int(record["seq"]),
                        self.integer(record, "step", optional=True),
                        str(record.get("kind", "")),
                        str(record.get("message", "")),
                    )
                )
            elif event == "stop":
                stop = record
            if event in ("fix", "sample", "gps_restored"):
                position = self.position(record)
                if position is not None:
                    positions.append(position)
            if isinstance(mono_s, int | float):
                last_s = mono_s
        if segment_start_s is not None and last_s is not None:
            duration_s += last_s - segment_start_s
        decisions = [replace(d, uploads=tuple(w)) for d, w in zip(decisions, walks, strict=True)]
        by_index = {d.index: d for d in decisions}
        timeline = [by_index[t.index] if isinstance(t, RecordedDecision) else t for t in timeline]
        return RecordedMission(
            source=self.source,
            starts=tuple(starts),
            timeline=tuple(timeline),
            decisions=tuple(decisions),
            samples=tuple(samples),
            positions=tuple(positions),
            waypoints=tuple(waypoints),
            alerts=tuple(alerts),
            rejections=rejections,
            fallbacks=fallbacks,
            stop=stop,
            duration_s=duration_s,
            problems=problems,
            visits=tuple(visits),
            lines=self.lines,
        )

    def sample(self, record) -> RecordedSample:
        values = self.get(record, "values", (dict,))
        for name, value in values.items():
            if value is not None and (
                not isinstance(value, int | float) or isinstance(value, bool)
            ):
                raise self.fail(record, f"values.{name}", f"not a number: {value!r}")
        return RecordedSample(
            seq=int(record["seq"]),
            step=self.integer(record, "step"),
            cell=self.cell(record, "cell"),
            values={str(k): None if v is None else float(v) for k, v in values.items()},
            lat_deg=self.number(record, "lat_deg", optional=True),
            lon_deg=self.number(record, "lon_deg", optional=True),
            time_unix_s=self.number(record, "time_unix_s", optional=True),
        )

    def position(self, record) -> RecordedPosition | None:
        lat = self.number(record, "lat_deg", optional=True)
        lon = self.number(record, "lon_deg", optional=True)
        if lat is None or lon is None:
            return None
        step = record.get("step")
        return RecordedPosition(
            seq=int(record["seq"]),
            step=step if isinstance(step, int) else -1,
            lat_deg=lat,
            lon_deg=lon,
            time_unix_s=self.number(record, "time_unix_s", optional=True),
        )
