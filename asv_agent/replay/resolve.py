"""The scenario and the policy a mission log names, found again and checked.

The scenario is loaded by the name the start event records and must have the recorded grid
hash. A planner is made by its name. A model is looked for by its card hash: first the file
the config named, then every `*.pt` in the folders given (`--models-dir`), then the project's
`models/` folder; the first whose card hash matches is used. A log written before the daemon
recorded card hashes has none to check: the recorded file is used as it is, or a file of the
same name in those folders.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from asv_agent.errors import InputError
from asv_agent.lake.catalog import load_scenario
from asv_agent.lake.scenario import Scenario
from asv_agent.policy.base import Policy
from asv_agent.policy.factory import MODEL_SUFFIX, SEARCH_MARK, make_policy
from asv_agent.replay.recorded import RecordedMission

PROJECT_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"


@dataclass(frozen=True)
class ResolvedPolicy:
    policy: Policy
    spec: str  # what was loaded: a planner name or a model file (with any +lookahead mark)
    note: str | None = None  # a warning worth printing (e.g. no card hash to check)


def recorded_scenario(recorded: RecordedMission) -> Scenario:
    """The start event's scenario, refused if its grid hash is not the recorded one."""
    start = recorded.start
    try:
        scenario = load_scenario(start.scenario)
    except InputError as error:
        problem = f"cannot load the recorded scenario {start.scenario!r} ({error.message})"
        raise InputError(recorded.source, problem, "start.scenario") from None
    if scenario.hash != start.scenario_hash:
        problem = (
            f"scenario {start.scenario!r} now has grid hash {scenario.hash[:12]}…, the mission "
            f"was flown on {start.scenario_hash[:12]}…: its grid or importance changed"
        )
        raise InputError(recorded.source, problem, "start.scenario_hash")
    for visit in recorded.visits:
        row, col = visit.cell
        if not scenario.grid.is_visitable(row, col):
            problem = f"step {visit.step} visits cell {[row, col]}, not a water cell of the grid"
            raise InputError(recorded.source, problem, recorded.where(visit.seq))
    return scenario


def card_sha256(policy: Policy) -> str | None:
    """The model card hash a policy reports (None for planners, or an older loader)."""
    value = getattr(policy, "card_sha256", None)
    return value if isinstance(value, str) else None


def recorded_policy(
    recorded: RecordedMission, scenario: Scenario, models_dirs: Sequence[str | Path] = ()
) -> ResolvedPolicy:
    """A fresh instance of the policy the mission flew."""
    start = recorded.start
    path, mark, depth = start.policy_spec.partition(SEARCH_MARK)
    if not path.endswith(MODEL_SUFFIX):
        try:
            return ResolvedPolicy(make_policy(start.policy_spec, scenario), start.policy_spec)
        except InputError as error:
            problem = f"cannot make the recorded policy ({error.message})"
            raise InputError(recorded.source, problem, "start.config.policy") from None
    wanted = start.model_card_sha256
    suffix = mark + depth
    if wanted is None:
        # Nothing to check the file against: the recorded path, or a file of the same name.
        named = [Path(path)] + [
            Path(d) / Path(path).name for d in [*models_dirs, PROJECT_MODELS_DIR]
        ]
        found = next((p for p in named if p.is_file()), None)
        if found is None:
            problem = f"the model {path} is not there (and the log records no card hash)"
            raise InputError(recorded.source, problem, "start.config.policy")
        note = f"{recorded.source}: the log records no model card hash; using {found} unchecked"
        return ResolvedPolicy(make_policy(str(found) + suffix, scenario), str(found) + suffix, note)
    for candidate in _model_candidates(Path(path), models_dirs):
        try:
            policy = make_policy(str(candidate) + suffix, scenario)
        except InputError:
            continue  # another scenario's model, or not a model: not the one
        if card_sha256(policy) == wanted:
            return ResolvedPolicy(policy, str(candidate) + suffix)
    searched = ", ".join(str(d) for d in [*models_dirs, PROJECT_MODELS_DIR])
    problem = (
        f"no model with card hash {wanted[:12]}… (recorded as {path}); looked there and in "
        f"{searched}: give the folder that holds it with --models-dir"
    )
    raise InputError(recorded.source, problem, "start.model_card_sha256")


def _model_candidates(recorded_path: Path, models_dirs: Sequence[str | Path]) -> list[Path]:
    candidates = [recorded_path] if recorded_path.is_file() else []
    for folder in [*map(Path, models_dirs), PROJECT_MODELS_DIR]:
        if folder.is_dir():
            candidates += sorted(folder.glob(f"*{MODEL_SUFFIX}"))
    unique: list[Path] = []
    for candidate in candidates:
        if candidate.resolve() not in {u.resolve() for u in unique}:
            unique.append(candidate)
    return unique
