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

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from asv_agent.config_fields import FieldReader, read_yaml_file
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
    r = _Reader(source)
    top = r.mapping(document, None, _KEYS)

    def path(key: str) -> Path | None:
        value = r.optional(top, key)
        return None if value is None else r.path(value, key, base_dir)

    name = r.text(r.optional(top, "name", default_name), "name")
    if not _NAME.fullmatch(name):
        raise r.fail("name", "use letters, digits, '.', '_' and '-' only")
    shoreline, grid_csv = path("shoreline"), path("grid_csv")
    if (shoreline is None) == (grid_csv is None):
        raise r.fail("shoreline", "give exactly one of 'shoreline' and 'grid_csv'")
    zones, importance_csv = path("importance_zones"), path("importance_csv")
    if zones is not None and importance_csv is not None:
        problem = "give at most one of 'importance_zones' and 'importance_csv'"
        raise r.fail("importance_csv", problem)
    r.only_with(top, "shore_margin_m", "shoreline")
    r.only_with(top, "origin", "grid_csv")
    r.only_with(top, "importance_default_level", "importance_zones")

    return ScenarioSpec(
        name=name,
        source=source,
        shoreline=shoreline,
        grid_csv=grid_csv,
        origin_latlon=_origin(r, r.optional(top, "origin")),
        cell_size_m=r.number(
            r.optional(top, "cell_size_m", DEFAULT_CELL_SIZE_M),
            "cell_size_m",
            above=0.0,
            finite=True,
        ),
        shore_margin_m=r.number(
            r.optional(top, "shore_margin_m", DEFAULT_SHORE_MARGIN_M),
            "shore_margin_m",
            low=0.0,
            finite=True,
        ),
        importance_zones=zones,
        importance_csv=importance_csv,
        importance_default_level=r.integer(
            r.optional(top, "importance_default_level", DEFAULT_ZONE_LEVEL),
            "importance_default_level",
            low=0,
            high=255,
        ),
        episode_steps=r.integer(
            r.optional(top, "episode_steps", DEFAULT_EPISODE_STEPS), "episode_steps", low=1
        ),
        reward=_reward(r, r.optional(top, "reward")),
    )


def _origin(r: _Reader, value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    origin = r.mapping(value, "origin", ("lat_deg", "lon_deg"))
    # UTM's latitudes
    lat = r.number(r.required(origin, "lat_deg", "origin"), "origin.lat_deg", -80.0, 84.0)
    lon = r.number(r.required(origin, "lon_deg", "origin"), "origin.lon_deg", -180.0, 180.0)
    return lat, lon


def _reward(r: _Reader, value: Any) -> RewardConfig:
    if value is None:
        return RewardConfig()
    reward = r.mapping(value, "reward", ("config", "c_illegal", "r_min", "r_max"))
    if "config" in reward:
        if len(reward) > 1:
            problem = "give either 'config' or 'c_illegal'/'r_min'/'r_max', not both"
            raise r.fail("reward", problem)
        number = r.integer(
            reward["config"], "reward.config", low=min(PAPER_TABLE5), high=max(PAPER_TABLE5)
        )
        return RewardConfig.paper_table5(number)
    default = RewardConfig()

    def read(key: str, fallback: float) -> float:
        return r.number(r.optional(reward, key, fallback), f"reward.{key}", finite=True)

    config = RewardConfig(
        c_illegal=read("c_illegal", default.c_illegal),
        r_min=read("r_min", default.r_min),
        r_max=read("r_max", default.r_max),
    )
    if not config.r_max > config.r_min:
        raise r.fail("reward.r_max", "r_max must be greater than r_min")
    return config


class _Reader(FieldReader):
    """The shared field readers, worded as scenario files have always worded their errors."""

    def unknown(self, field_name: str, allowed: tuple[str, ...]) -> InputError:
        return self.fail(field_name, f"unknown key; known keys are {', '.join(allowed)}")

    def out_of_range(
        self, field_name: str, value: float, low: float | None, high: float | None
    ) -> InputError:
        if low is not None and value < low:
            return self.fail(field_name, f"must be ≥ {low:g}, not {value:g}")
        return self.fail(field_name, f"must be ≤ {high:g}, not {value:g}")
