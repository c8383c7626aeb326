"""Connection URLs, checked before MAVSDK sees them, and the link's own options.

MAVSDK ≥ 4 URLs: `serial:///dev/ttyACM0:57600` (also `serial_flowcontrol://`), `udpin://HOST:PORT`
(listen; the simulator or a radio sends here), `udpout://HOST:PORT`, `tcpin://`, `tcpout://`.
MAVSDK's older `udp://` form is refused: it meant "listen", which udpin now says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from asv_agent.errors import InputError

SERIAL_SCHEMES = ("serial", "serial_flowcontrol")
NETWORK_SCHEMES = ("udpin", "udpout", "tcpin", "tcpout")
COMPONENTS = ("companion", "ground_station")


def validate_connection_url(url: str, source: str = "autopilot link", field: str = "url") -> str:
    """Return `url` if MAVSDK can take it, else raise InputError(source, problem, field)."""
    examples = "e.g. serial:///dev/ttyACM0:57600 or udpin://127.0.0.1:14550"
    scheme, sep, rest = str(url).partition("://")
    if not sep or scheme not in SERIAL_SCHEMES + NETWORK_SCHEMES:
        known = ", ".join(f"{s}://" for s in SERIAL_SCHEMES + NETWORK_SCHEMES)
        raise InputError(source, f"{url!r} is not a MAVSDK URL ({known}; {examples})", field)
    where, colon, number = rest.rpartition(":")
    if scheme in SERIAL_SCHEMES:
        if not colon:  # MAVSDK allows leaving out the baud rate
            where, number = rest, ""
        if not where.startswith("/") and not where.upper().startswith("COM"):
            raise InputError(source, f"{url!r} names no serial device ({examples})", field)
        if number and (not number.isdigit() or int(number) == 0):
            raise InputError(source, f"{url!r} has a baud rate that is not a number", field)
        return url
    if not colon or not where:
        raise InputError(source, f"{url!r} is not {scheme}://HOST:PORT ({examples})", field)
    if not number.isdigit() or not 1 <= int(number) <= 65535:
        raise InputError(source, f"{url!r} has port {number!r}, not 1…65535", field)
    return url


def is_serial(url: str) -> bool:
    return url.partition("://")[0] in SERIAL_SCHEMES


@dataclass(frozen=True)
class LinkOptions:
    """How the link behaves; every time is in seconds."""

    component: str = "companion"  # how MAVSDK presents us: 'companion' or 'ground_station'
    link_timeout_s: float = 3.0  # no heartbeat for this long: Telemetry.connected is False
    # A serial device can vanish (USB unplugged, autopilot rebooted): after this long without
    # a heartbeat the connection is closed and opened again, and again every as long. None:
    # never. Network links need no reopening (MAVSDK picks a restarted peer up by itself), so
    # they are only reopened with reopen_network_links, which the tests use.
    reopen_after_s: float | None = 5.0
    reopen_network_links: bool = False

    def __post_init__(self) -> None:
        if self.component not in COMPONENTS:
            raise ValueError(f"component must be one of {COMPONENTS}, not {self.component!r}")
        if not (math.isfinite(self.link_timeout_s) and self.link_timeout_s > 0):
            raise ValueError(f"link_timeout_s must be > 0, not {self.link_timeout_s!r}")
        reopen = self.reopen_after_s
        if reopen is not None and not (math.isfinite(reopen) and reopen > 0):
            raise ValueError(f"reopen_after_s must be > 0 or None, not {reopen!r}")

    def reopens(self, url: str) -> bool:
        """Whether a silent link on `url` gets closed and opened again."""
        return self.reopen_after_s is not None and (self.reopen_network_links or is_serial(url))
