"""systemd's notify protocol (sd_notify(3)) in a few lines, without libsystemd.

systemd starts a `Type=notify` service with $NOTIFY_SOCKET: an AF_UNIX datagram socket, named
by a path or, with a leading '@', in the abstract namespace. A message is one datagram of
newline-separated `KEY=VALUE` lines: `READY=1`, `STATUS=…`, `WATCHDOG=1`, `STOPPING=1`. With
`WatchdogSec=` in the unit, systemd also passes $WATCHDOG_USEC (and $WATCHDOG_PID), and restarts
the service when no `WATCHDOG=1` arrives within that time.

Outside systemd the variables are unset and every call does nothing, so `asv-agent run`
behaves the same from a terminal. Sending never blocks and never raises: a boat must not stop
because its supervisor could not be told something (a failure is logged once).

`MissionNotifier` maps the mission service onto the protocol: READY once the autopilot is
connected (the model was loaded before), a watchdog ping from the decision loop's own ticks,
so that a hung loop gets restarted, a STATUS line with the step and the mode, and STOPPING at
the end.
"""

from __future__ import annotations

import math
import os
import socket
import time
from collections.abc import Callable, Mapping
from types import TracebackType
from typing import TYPE_CHECKING, Any

import structlog

if TYPE_CHECKING:
    from asv_agent.mission.daemon import MissionDaemon

_log = structlog.get_logger("asv_agent.sdnotify")


def notify_address(value: str | None) -> str | bytes | None:
    """The socket address in $NOTIFY_SOCKET, as `socket.sendto` takes it; None if unusable."""
    if not value:
        return None
    if value.startswith("@"):
        return b"\0" + value[1:].encode()  # abstract namespace
    if value.startswith("/"):
        return value
    return None  # e.g. systemd ≥ 254's vsock: addresses, which a boat's systemd does not use


def watchdog_interval_s(environ: Mapping[str, str], pid: int) -> float | None:
    """How often to ping: half of $WATCHDOG_USEC, as sd_watchdog_enabled(3) advises.

    None when there is no watchdog, or when $WATCHDOG_PID names another process (the watchdog
    then belongs to a parent that passed its environment on).
    """
    usec = environ.get("WATCHDOG_USEC", "")
    if not usec.isdigit() or int(usec) == 0:
        return None
    owner = environ.get("WATCHDOG_PID", "")
    if owner and (not owner.isdigit() or int(owner) != pid):
        return None
    return int(usec) / 1e6 / 2


class SystemdNotifier:
    """A client of the notify socket; every method is a no-op outside systemd."""

    def __init__(
        self,
        environ: Mapping[str, str] | None = None,
        *,
        monotonic_s: Callable[[], float] = time.monotonic,
    ) -> None:
        env = os.environ if environ is None else environ
        self._address = notify_address(env.get("NOTIFY_SOCKET"))
        self.watchdog_interval_s = (
            watchdog_interval_s(env, os.getpid()) if self._address is not None else None
        )
        self._monotonic_s = monotonic_s
        self._last_ping_s = -math.inf
        self._last_status: str | None = None
        self._socket: socket.socket | None = None
        self._failed = False

    @property
    def enabled(self) -> bool:
        return self._address is not None

    def send(self, *assignments: str) -> bool:
        """Send `KEY=VALUE` lines in one datagram; True if it left."""
        if self._address is None:
            return False
        try:
            if self._socket is None:
                self._socket = socket.socket(
                    socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC
                )
                self._socket.setblocking(False)  # a full queue drops the message, never stalls
            self._socket.sendto("\n".join(assignments).encode(), self._address)
        except OSError as error:
            if not self._failed:
                self._failed = True
                _log.warning("sdnotify.send_failed", error=str(error), message=assignments[0])
            return False
        return True

    def ready(self, status: str | None = None) -> bool:
        lines = ["READY=1"] + ([] if status is None else [f"STATUS={status}"])
        sent = self.send(*lines)
        if sent and status is not None:
            self._last_status = status
        return sent

    def status(self, text: str) -> bool:
        """A one-line status for `systemctl status`; sent only when it changed."""
        if text == self._last_status:
            return False
        self._last_status = text
        return self.send(f"STATUS={text}")

    def watchdog(self) -> bool:
        """Ping the watchdog, at most once per interval (call it as often as you like)."""
        if self.watchdog_interval_s is None:
            return False
        now = self._monotonic_s()
        if now - self._last_ping_s < self.watchdog_interval_s:
            return False
        self._last_ping_s = now
        return self.send("WATCHDOG=1")

    def stopping(self, status: str | None = None) -> bool:
        return self.send("STOPPING=1", *([] if status is None else [f"STATUS={status}"]))

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None


class MissionNotifier:
    """Tells systemd how the mission service is doing, through `run_mission`'s hooks.

        with MissionNotifier(SystemdNotifier()) as notifier:
            asyncio.run(run_mission(prepared, **notifier.hooks()))

    Leaving the block sends STOPPING=1, however the mission ended.
    """

    def __init__(self, notifier: SystemdNotifier) -> None:
        self.notifier = notifier
        self._daemon: MissionDaemon | None = None
        self._patrolling = False

    def hooks(self) -> dict[str, Any]:
        """The keyword arguments of `run_mission` that feed this notifier."""
        return {
            "on_connected": self.connected,
            "on_daemon": self.attach,
            "on_ready": self.patrolling,
            "on_tick": self.tick,
        }

    def connected(self) -> None:
        """The autopilot answered; the scenario and the model were loaded before."""
        self.notifier.ready(status="autopilot connected")

    def attach(self, daemon: MissionDaemon) -> None:
        self._daemon = daemon

    def patrolling(self) -> None:
        """Connected, armed and with a fix: the first decision comes next."""
        self._patrolling = True
        self.tick()

    def tick(self) -> None:
        """Called by the decision loop at every step and while it waits or polls."""
        self.notifier.watchdog()
        if self._daemon is not None:
            self.notifier.status(self.status_text(self._daemon))

    def status_text(self, daemon: MissionDaemon) -> str:
        telemetry = daemon.link.telemetry
        if not self._patrolling:
            missing = [
                what
                for what, ok in (
                    ("a heartbeat", telemetry.connected),
                    ("arming", telemetry.armed),
                    ("a GPS fix", telemetry.has_position_fix),
                )
                if not ok
            ]
            return "waiting for " + ", ".join(missing) if missing else "starting"
        text = f"step {daemon.step}/{daemon.mission.steps}, {telemetry.flight_mode.value}"
        return text if telemetry.connected else text + ", link lost"

    def __enter__(self) -> MissionNotifier:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        daemon = self._daemon
        where = "" if daemon is None else f" at step {daemon.step}/{daemon.mission.steps}"
        why = "" if exc is None else f": {exc!r}"[:200]
        self.notifier.stopping(status=f"stopped{where}{why}")
        self.notifier.close()
