"""Fixtures for the simulated-autopilot tests."""

from __future__ import annotations

import pytest
from sim_helpers import small_scenario

from asv_agent.lake.scenario import Scenario


@pytest.fixture
def scenario() -> Scenario:
    return small_scenario()
