"""Fixtures for the simulated-autopilot tests."""

from __future__ import annotations

import pytest

from asv_agent.lake.scenario import Scenario
from tests.sim.sim_helpers import small_scenario


@pytest.fixture
def scenario() -> Scenario:
    return small_scenario()
