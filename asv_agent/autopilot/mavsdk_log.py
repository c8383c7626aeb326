"""MAVSDK's own log lines, routed into structlog instead of coloured text on stderr.

`mavsdk.log_subscribe` takes one callback for the whole process (the C library keeps one), so
this module installs it once. The callback runs on MAVSDK's threads; it must never raise into
C, and returning True tells MAVSDK not to print the line itself.
"""

from __future__ import annotations

import threading

import mavsdk
import structlog

_log = structlog.get_logger("asv_agent.mavsdk")

_METHODS = {
    mavsdk.LogLevel.DEBUG: "debug",
    mavsdk.LogLevel.INFO: "info",
    mavsdk.LogLevel.WARN: "warning",
    mavsdk.LogLevel.ERROR: "error",
}

_install_lock = threading.Lock()
_installed = False


def forward_mavsdk_logs() -> None:
    """Route every MAVSDK log line to the structlog event `mavsdk.log`. Idempotent.

    Call it before creating a `Mavsdk`, or its first lines still go to stderr."""
    global _installed
    with _install_lock:
        if not _installed:
            mavsdk.log_subscribe(_on_mavsdk_log)
            _installed = True


def _on_mavsdk_log(level: mavsdk.LogLevel, message: str, file: str | None, line: int) -> bool:
    try:
        emit = getattr(_log, _METHODS.get(level, "info"))
        emit("mavsdk.log", mavsdk_level=level.name, message=message, file=file, line=line)
    except Exception:
        pass  # a lost log line is better than an exception raised into C
    return True
