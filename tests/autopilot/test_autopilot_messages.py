"""MavlinkDirect's JSON fields: valid messages decode, bad ones name the field."""

from __future__ import annotations

import json
import math

import pytest

from asv_agent.autopilot.messages import (
    decode_heartbeat,
    decode_mission_item_reached,
    decode_named_value,
)
from asv_agent.errors import InputError


def nvf(**fields) -> str:
    return json.dumps({"message_name": "NAMED_VALUE_FLOAT", **fields})


def test_named_value_float_decodes_to_name_value_and_boot_time():
    name, value, time_boot_ms = decode_named_value(nvf(name="PH", value=7.25, time_boot_ms=208))
    assert (name, value, time_boot_ms) == ("PH", 7.25, 208)


def test_a_non_finite_reading_sent_as_null_becomes_nan():
    # That is how MavlinkDirect renders NaN and ±inf.
    assert math.isnan(decode_named_value(nvf(name="DO", value=None, time_boot_ms=1)).value)


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"name": "", "value": 1.0, "time_boot_ms": 1}, "name"),
        ({"name": 3, "value": 1.0, "time_boot_ms": 1}, "name"),
        ({"name": "PH", "value": "7", "time_boot_ms": 1}, "value"),
        ({"name": "PH", "value": 7.0}, "time_boot_ms"),
    ],
)
def test_a_bad_named_value_float_names_the_message_and_the_field(fields, field):
    with pytest.raises(InputError) as caught:
        decode_named_value(nvf(**fields))
    assert caught.value.field == field
    assert "NAMED_VALUE_FLOAT" in caught.value.message


def test_fields_that_are_not_json_are_bad_input():
    with pytest.raises(InputError, match="not JSON"):
        decode_heartbeat("{oops")


def test_heartbeat_and_mission_item_reached_decode_their_fields():
    heartbeat = decode_heartbeat(json.dumps({"autopilot": 3, "base_mode": 129, "custom_mode": 10}))
    assert (heartbeat.autopilot, heartbeat.base_mode, heartbeat.custom_mode) == (3, 129, 10)
    assert heartbeat.is_from_autopilot
    assert not decode_heartbeat(
        json.dumps({"autopilot": 8, "base_mode": 0, "custom_mode": 0})
    ).is_from_autopilot
    assert decode_mission_item_reached(json.dumps({"seq": 4})) == 4
