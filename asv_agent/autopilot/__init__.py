"""The autopilot link: telemetry, waypoint upload and modes over MAVLink (MAVSDK ≥ 4).

Nothing here knows about patrolling. The daemon programs against `AutopilotLink`; the MAVSDK
implementation is `asv_agent.autopilot.mavsdk_link.MavsdkLink` (imported from there, so that
this package can be imported without loading MAVSDK's native library).
"""

from asv_agent.autopilot.connection import LinkOptions, validate_connection_url
from asv_agent.autopilot.interface import (
    AutopilotKind,
    AutopilotLink,
    CommandResult,
    FlightMode,
    GpsFix,
    LinkError,
    NamedValue,
    ReachedEvent,
    ReachSource,
    Telemetry,
    UploadResult,
)

__all__ = [
    "AutopilotKind",
    "AutopilotLink",
    "CommandResult",
    "FlightMode",
    "GpsFix",
    "LinkError",
    "LinkOptions",
    "NamedValue",
    "ReachSource",
    "ReachedEvent",
    "Telemetry",
    "UploadResult",
    "validate_connection_url",
]
