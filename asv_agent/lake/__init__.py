"""The lake: a georeferenced grid of cells, importance maps and scenarios (no I/O beyond loading).

The names below are the layer's public API; docs/lake.md describes the rules behind them.
"""

from asv_agent.lake.catalog import (
    build_scenario,
    builtin_scenario,
    builtin_scenario_names,
    default_csv_georeference,
    load_csv_scenario,
    load_scenario,
)
from asv_agent.lake.csv_grid import load_grid_csv, load_importance_csv
from asv_agent.lake.grid import Georeference, LakeGrid, scenario_hash, utm_epsg_for
from asv_agent.lake.importance import (
    PAPER_LEVELS,
    ImportanceZone,
    homogeneous_importance,
    level_counts,
    load_importance_zones,
    raster_importance,
)
from asv_agent.lake.scenario import PatrolParams, RewardConfig, Scenario
from asv_agent.lake.scenario_file import ScenarioSpec, read_scenario_file
from asv_agent.lake.shoreline import grid_from_shoreline, load_shoreline, to_grid_crs

__all__ = [
    "PAPER_LEVELS",
    "Georeference",
    "ImportanceZone",
    "LakeGrid",
    "PatrolParams",
    "RewardConfig",
    "Scenario",
    "ScenarioSpec",
    "build_scenario",
    "builtin_scenario",
    "builtin_scenario_names",
    "default_csv_georeference",
    "grid_from_shoreline",
    "homogeneous_importance",
    "level_counts",
    "load_csv_scenario",
    "load_grid_csv",
    "load_importance_csv",
    "load_importance_zones",
    "load_scenario",
    "load_shoreline",
    "raster_importance",
    "read_scenario_file",
    "scenario_hash",
    "to_grid_crs",
    "utm_epsg_for",
]
