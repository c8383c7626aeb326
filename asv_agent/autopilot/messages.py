"""Decoding the raw MAVLink messages that MAVSDK's MavlinkDirect plugin hands over as JSON.

MavlinkDirect gives `fields_json`, e.g. {"message_name":"NAMED_VALUE_FLOAT","name":"PH",
"time_boot_ms":208,"value":7.2}. Non-finite floats arrive as null. A message that does not
decode raises InputError naming the message and the field; the link logs it and goes on.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from asv_agent.autopilot.interface import NamedValue
from asv_agent.errors import InputError

MAV_AUTOPILOT_INVALID = 8  # what ground stations and companions put in HEARTBEAT.autopilot


@dataclass(frozen=True)
class Heartbeat:
    autopilot: int
    base_mode: int
    custom_mode: int

    @property
    def is_from_autopilot(self) -> bool:
        return self.autopilot != MAV_AUTOPILOT_INVALID


def decode_heartbeat(fields_json: str) -> Heartbeat:
    fields = _fields("HEARTBEAT", fields_json)
    return Heartbeat(
        autopilot=_integer(fields, "HEARTBEAT", "autopilot"),
        base_mode=_integer(fields, "HEARTBEAT", "base_mode"),
        custom_mode=_integer(fields, "HEARTBEAT", "custom_mode"),
    )


def decode_mission_item_reached(fields_json: str) -> int:
    """The seq of a MISSION_ITEM_REACHED."""
    return _integer(_fields("MISSION_ITEM_REACHED", fields_json), "MISSION_ITEM_REACHED", "seq")


def decode_named_value(fields_json: str) -> NamedValue:
    source = "NAMED_VALUE_FLOAT"
    fields = _fields(source, fields_json)
    name = fields.get("name")
    if not isinstance(name, str) or not name.strip("\x00 "):
        raise InputError(_source(source), f"must be a non-empty string, not {name!r}", "name")
    value = fields.get("value")
    if value is None:  # NaN or ±inf on the wire
        value = math.nan
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(_source(source), f"must be a number, not {value!r}", "value")
    return NamedValue(
        name=name.strip("\x00 "),
        value=float(value),
        time_boot_ms=_integer(fields, source, "time_boot_ms"),
    )


def _fields(message_name: str, fields_json: str) -> dict[str, Any]:
    try:
        fields = json.loads(fields_json)
    except (TypeError, ValueError) as error:
        raise InputError(_source(message_name), f"fields are not JSON: {error}") from None
    if not isinstance(fields, dict):
        raise InputError(_source(message_name), "fields are not a JSON object")
    return fields


def _integer(fields: dict[str, Any], message_name: str, name: str) -> int:
    value = fields.get(name)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(_source(message_name), f"must be an integer ≥ 0, not {value!r}", name)
    return value


def _source(message_name: str) -> str:
    return f"MAVLink {message_name}"
