"""Scenario files: a strictly checked YAML description of a grid, its importance and the model.

```yaml
name: my-lake                     # optional; letters, digits, '.', '_', '-'; default: file stem
shoreline: my_lake.geojson        # the water (WGS84 GeoJSON), or:
# grid_csv: my_grid.csv           #   a 0/1 grid prepared elsewhere
# origin: {lat_deg: -25.24, lon_deg: -57.40}   # grid_csv only: the grid's north-west corner
cell_size_m: 580                  # default 580
shore_margin_m: 100               # shoreline only; default 100
importance_zones: zones.geojson   # optional: polygons with a `level`, or:
# importance_csv: importance.csv  #   a 0…255 matrix of the grid's shape
importance_default_level: 51      # importance_zones only: cells in no zone; default 51
episode_steps: 300                # default 300
reward: {config: 5}               # paper Table 5, or {c_illegal: -10, r_min: -0.5, r_max: 5}
```

Paths are relative to the YAML file. An unknown key, a wrong type or a bad combination raises
`InputError` naming the file and the field. Nothing is built here: `read_scenario_file` returns a
`ScenarioSpec`, which `asv_agent.lake.catalog.build_scenario` turns into a `Scenario`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from asv_agent.config_fields import read_yaml_file
from asv_agent.errors import InputError
from asv_agent.lake.importance import DEFAULT_ZONE_LEVEL
from asv_agent.lake.scenario import PAPER_TABLE5, RewardConfig
from asv_agent.lake.shoreline import DEFAULT_CELL_SIZE_M, DEFAULT_SHORE_MARGIN_M

DEFAULT_EPISODE_STEPS = 300
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_KEYS = (
    "name",
    "shoreline",
    "grid_csv",
    "origin",
    "cell_size_m",
    "shore_margin_m",
    "importance_zones",
    "importance_csv",
    "importance_default_level",
    "episode_steps",
    "reward",
)


@dataclass(frozen=True)
class ScenarioSpec:
    """A checked description of a scenario, with absolute paths; exactly one of the two grids."""

    name: str
    source: str  # where the description came from, for messages
    shoreline: Path | None = None
    grid_csv: Path | None = None
    origin_latlon: tuple[float, float] | None = None
    cell_size_m: float = DEFAULT_CELL_SIZE_M
    shore_margin_m: float = DEFAULT_SHORE_MARGIN_M
    importance_zones: Path | None = None
    importance_csv: Path | None = None
    importance_default_level: int = DEFAULT_ZONE_LEVEL
    episode_steps: int = DEFAULT_EPISODE_STEPS
    reward: RewardConfig = field(default_factory=RewardConfig)


def read_scenario_file(path: str | Path) -> ScenarioSpec:
    """Parse and check a YAML scenario file."""
    path = Path(path)
    return parse_scenario(
        read_yaml_file(path), str(path), base_dir=path.parent, default_name=path.stem
    )


def parse_scenario(
    document: object, source: str, *, base_dir: Path, default_name: str
) -> ScenarioSpec:
    """Check a parsed YAML document (a mapping) and resolve its paths against `base_dir`."""
    if not isinstance(document, dict):
        raise InputError(source, "a scenario file must be a mapping of keys to values")
    fields = _Fields(document, source)
    for key in document:
        if key not in _KEYS:
            raise InputError(source, f"unknown key; known keys are {', '.join(_KEYS)}", str(key))

    name = fields.text("name") or default_name
    if not _NAME.fullmatch(name):
        raise InputError(source, "use letters, digits, '.', '_' and '-' only", "name")
    shoreline, grid_csv = fields.path("shoreline", base_dir), fields.path("grid_csv", base_dir)
    if (shoreline is None) == (grid_csv is None):
        raise InputError(source, "give exactly one of 'shoreline' and 'grid_csv'", "shoreline")
    zones = fields.path("importance_zones", base_dir)
    importance_csv = fields.path("importance_csv", base_dir)
    if zones is not None and importance_csv is not None:
        problem = "give at most one of 'importance_zones' and 'importance_csv'"
        raise InputError(source, problem, "importance_csv")
    fields.only_with("shore_margin_m", "shoreline", shoreline)
    fields.only_with("origin", "grid_csv", grid_csv)
    fields.only_with("importance_default_level", "importance_zones", zones)

    return ScenarioSpec(
        name=name,
        source=source,
        shoreline=shoreline,
        grid_csv=grid_csv,
        origin_latlon=_origin(fields),
        cell_size_m=fields.number("cell_size_m", DEFAULT_CELL_SIZE_M, positive=True),
        shore_margin_m=fields.number("shore_margin_m", DEFAULT_SHORE_MARGIN_M, low=0.0),
        importance_zones=zones,
        importance_csv=importance_csv,
        importance_default_level=fields.integer(
            "importance_default_level", DEFAULT_ZONE_LEVEL, low=0, high=255
        ),
        episode_steps=fields.integer("episode_steps", DEFAULT_EPISODE_STEPS, low=1),
        reward=_reward(fields),
    )


def _origin(fields: _Fields) -> tuple[float, float] | None:
    origin = fields.mapping("origin", ("lat_deg", "lon_deg"))
    if origin is None:
        return None
    lat = origin.number("lat_deg", None, low=-80.0, high=84.0)  # UTM's latitudes
    lon = origin.number("lon_deg", None, low=-180.0, high=180.0)
    return lat, lon


def _reward(fields: _Fields) -> RewardConfig:
    reward = fields.mapping("reward", ("config", "c_illegal", "r_min", "r_max"))
    if reward is None:
        return RewardConfig()
    if "config" in reward.document:
        if len(reward.document) > 1:
            problem = "give either 'config' or 'c_illegal'/'r_min'/'r_max', not both"
            raise InputError(fields.source, problem, "reward")
        number = reward.integer("config", None, low=min(PAPER_TABLE5), high=max(PAPER_TABLE5))
        return RewardConfig.paper_table5(number)
    default = RewardConfig()
    config = RewardConfig(
        c_illegal=reward.number("c_illegal", default.c_illegal),
        r_min=reward.number("r_min", default.r_min),
        r_max=reward.number("r_max", default.r_max),
    )
    if not config.r_max > config.r_min:
        raise InputError(fields.source, "r_max must be greater than r_min", "reward.r_max")
    return config


class _Fields:
    """Typed access to a YAML mapping; every error names the source and the dotted field."""

    def __init__(self, document: dict[Any, Any], source: str, prefix: str = "") -> None:
        self.document = document
        self.source = source
        self.prefix = prefix

    def _fail(self, key: str, problem: str) -> InputError:
        return InputError(self.source, problem, self.prefix + key)

    def text(self, key: str) -> str | None:
        value = self.document.get(key)
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise self._fail(key, f"must be a non-empty string, not {value!r}")
        return value

    def path(self, key: str, base_dir: Path) -> Path | None:
        value = self.text(key)
        return None if value is None else (base_dir / value).resolve()

    def number(
        self,
        key: str,
        default: float | None,
        *,
        low: float | None = None,
        high: float | None = None,
        positive: bool = False,
    ) -> float:
        value = self.document.get(key)
        if value is None:
            if default is None:
                raise self._fail(key, "missing")
            return default
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self._fail(key, f"must be a number, not {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self._fail(key, f"must be a finite number, not {value}")
        if positive and value <= 0:
            raise self._fail(key, f"must be > 0, not {value:g}")
        if low is not None and value < low:
            raise self._fail(key, f"must be ≥ {low:g}, not {value:g}")
        if high is not None and value > high:
            raise self._fail(key, f"must be ≤ {high:g}, not {value:g}")
        return value

    def integer(
        self, key: str, default: int | None, *, low: int | None = None, high: int | None = None
    ) -> int:
        value = self.document.get(key)
        if value is None:
            if default is None:
                raise self._fail(key, "missing")
            return default
        if isinstance(value, bool) or not isinstance(value, int):
            raise self._fail(key, f"must be an integer, not {value!r}")
        if low is not None and value < low:
            raise self._fail(key, f"must be ≥ {low}, not {value}")
        if high is not None and value > high:
            raise self._fail(key, f"must be ≤ {high}, not {value}")
        return value

    def mapping(self, key: str, keys: tuple[str, ...]) -> _Fields | None:
        value = self.document.get(key)
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self._fail(key, f"must be a mapping with keys {', '.join(keys)}")
        for inner in value:
            if inner not in keys:
                problem = f"unknown key; known keys are {', '.join(keys)}"
                raise InputError(self.source, problem, f"{self.prefix}{key}.{inner}")
        return _Fields(value, self.source, f"{self.prefix}{key}.")

    def only_with(self, key: str, needed: str, needed_value: object) -> None:
        if key in self.document and needed_value is None:
            raise self._fail(key, f"only applies together with '{needed}'")
