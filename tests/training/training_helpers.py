"""A small lake and a seconds-long training config, shared by the training tests."""

from __future__ import annotations

import dataclasses

from asv_agent.lake.scenario import Scenario
from asv_agent.training.config import TrainConfig, preset
from tests.conftest import SMALL_LAKE, make_scenario


def small_lake() -> Scenario:
    return make_scenario(SMALL_LAKE, name="small-lake", episode_steps=40)


def other_lake() -> Scenario:
    """The same shape with the island moved: another grid hash."""
    visitable = SMALL_LAKE.copy()
    visitable[2, 3], visitable[2, 2] = True, False
    return make_scenario(visitable, name="other-lake", episode_steps=40)


def tiny_config(**changes) -> TrainConfig:
    """The `tiny` preset (egocentric network, 8 environments): learns the small lake in seconds."""
    return dataclasses.replace(preset("tiny"), **changes)
