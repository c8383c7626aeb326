"""Time on a boat computer that may have no clock.

Timing uses the monotonic clock only. Data is stamped with UNIX time from the system clock when
it is set, else from the autopilot's GPS time (SYSTEM_TIME), else left unstamped; every stamp
says where it came from.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

# A system clock before this (2025-01-01) has not been set: a Raspberry Pi without an RTC or
# network boots at the last shutdown time or at 1970.
CLOCK_SET_AFTER_UNIX_S = 1_735_689_600.0


@dataclass(frozen=True)
class Stamp:
    monotonic_s: float
    unix_s: float | None
    source: str  # "system", "gps" or "none"


class MissionClock:
    def __init__(
        self,
        gps_unix_s_at: Callable[[float], float | None] | None = None,
        system_unix_s: Callable[[], float] = time.time,
        monotonic_s: Callable[[], float] = time.monotonic,
    ) -> None:
        self._gps_unix_s_at = gps_unix_s_at
        self._system_unix_s = system_unix_s
        self._monotonic_s = monotonic_s

    def monotonic_s(self) -> float:
        return self._monotonic_s()

    def stamp(self) -> Stamp:
        now = self._monotonic_s()
        system = self._system_unix_s()
        if system >= CLOCK_SET_AFTER_UNIX_S:
            return Stamp(now, system, "system")
        gps = self._gps_unix_s_at(now) if self._gps_unix_s_at else None
        if gps is not None and gps >= CLOCK_SET_AFTER_UNIX_S:
            return Stamp(now, gps, "gps")
        return Stamp(now, None, "none")
