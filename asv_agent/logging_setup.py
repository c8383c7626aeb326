"""structlog configuration: JSON events, one per line, for journald (or a terminal)."""

from __future__ import annotations

import logging
import sys

import structlog


class _CurrentStream:
    """sys.stdout or sys.stderr as it is at each write, not as it was when configured (tests
    and tools replace them)."""

    def __init__(self, name: str) -> None:
        self._name = name

    def write(self, text: str) -> int:
        return getattr(sys, self._name).write(text)

    def flush(self) -> None:
        getattr(sys, self._name).flush()


def configure_logging(level: str = "info", to: str = "stdout") -> None:
    """Every event as one JSON object on stdout (or stderr), at `level` or above."""
    structlog.configure(
        processors=[
            structlog.contextvars.merge_contextvars,
            structlog.processors.add_log_level,
            structlog.processors.TimeStamper(fmt="iso", utc=True),
            structlog.processors.format_exc_info,
            structlog.processors.JSONRenderer(sort_keys=False, default=str),
        ],
        wrapper_class=structlog.make_filtering_bound_logger(
            logging.getLevelNamesMapping()[level.upper()]
        ),
        logger_factory=structlog.WriteLoggerFactory(_CurrentStream(to)),
        cache_logger_on_first_use=False,
    )
