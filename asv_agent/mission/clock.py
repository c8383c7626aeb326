"""Time on a boat computer that may have no clock.

Timing uses the monotonic clock only. Data is stamped with UNIX time from the system clock
once the kernel says it is synchronised, else from the autopilot's GPS time (SYSTEM_TIME), else
from a plausible but unsynchronised system clock, else not at all; every stamp says which.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from collections.abc import Callable
from dataclasses import dataclass

# A system clock before this (2025-01-01) has not been set: a Raspberry Pi without an RTC or
# network boots at the last shutdown time or at 1970.
CLOCK_SET_AFTER_UNIX_S = 1_735_689_600.0


TIME_ERROR = 5  # adjtimex(2): the clock is not synchronised


def system_clock_synchronised() -> bool | None:
    """What the kernel says (adjtimex): True once NTP/chrony/timesyncd has synchronised the
    clock, False if not; None where it cannot be asked. A clock restored by fake-hwclock at
    boot reads as a plausible date, but stays unsynchronised until the network comes."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        timex = ctypes.create_string_buffer(512)  # struct timex, modes = 0: read only
        state = libc.adjtimex(timex)
    except (OSError, AttributeError):
        return None
    return None if state < 0 else state != TIME_ERROR


@dataclass(frozen=True)
class Stamp:
    monotonic_s: float
    unix_s: float | None
    source: str  # "system", "gps", "system-unsynchronised" or "none"


class MissionClock:
    def __init__(
        self,
        gps_unix_s_at: Callable[[float], float | None] | None = None,
        system_unix_s: Callable[[], float] = time.time,
        monotonic_s: Callable[[], float] = time.monotonic,
        synchronised: Callable[[], bool | None] = system_clock_synchronised,
    ) -> None:
        self._gps_unix_s_at = gps_unix_s_at
        self._system_unix_s = system_unix_s
        self._monotonic_s = monotonic_s
        self._synchronised = synchronised
        self._synchronised_seen = False

    def monotonic_s(self) -> float:
        return self._monotonic_s()

    def _synchronised_now(self) -> bool:
        if not self._synchronised_seen:
            # Once synchronised the clock stays good, so the kernel is asked until it is.
            self._synchronised_seen = self._synchronised() is not False
        return self._synchronised_seen

    def stamp(self) -> Stamp:
        """The best UNIX time there is: a synchronised system clock, else the autopilot's GPS
        time, else an unsynchronised but plausible system clock (said so), else none."""
        now = self._monotonic_s()
        system = self._system_unix_s()
        plausible = system >= CLOCK_SET_AFTER_UNIX_S
        if plausible and self._synchronised_now():
            return Stamp(now, system, "system")
        gps = self._gps_unix_s_at(now) if self._gps_unix_s_at else None
        if gps is not None and gps >= CLOCK_SET_AFTER_UNIX_S:
            return Stamp(now, gps, "gps")
        if plausible:
            return Stamp(now, system, "system-unsynchronised")
        return Stamp(now, None, "none")
