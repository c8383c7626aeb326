"""MavsdkLink offers the whole AutopilotLink interface, with the same parameters."""

from __future__ import annotations

import inspect

import pytest

from asv_agent.autopilot import AutopilotLink
from asv_agent.autopilot.mavsdk_link import MavsdkLink

MEMBERS = sorted(
    name
    for name, _ in inspect.getmembers(AutopilotLink)
    if not name.startswith("_") and name not in dir(object)
)


def test_the_interface_has_the_members_the_daemon_needs():
    assert {"telemetry", "upload_waypoint", "set_mode", "wait_reached", "named_values"} <= set(
        MEMBERS
    )


@pytest.mark.parametrize("name", MEMBERS)
def test_mavsdk_link_implements_each_member_with_the_same_parameters(name):
    wanted, offered = getattr(AutopilotLink, name), getattr(MavsdkLink, name)
    if isinstance(wanted, property):
        assert isinstance(offered, property)
        return
    assert (
        inspect.signature(offered).parameters.keys() == inspect.signature(wanted).parameters.keys()
    )
    for parameter in inspect.signature(wanted).parameters.values():
        assert inspect.signature(offered).parameters[parameter.name].default == parameter.default
    assert inspect.iscoroutinefunction(offered) == inspect.iscoroutinefunction(wanted)
