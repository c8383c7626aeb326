"""Waiting on a flight of tests.mission.harness for what the resilience cases look for."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable


async def wait_for_alert(flight, kind: str, timeout_s: float = 30.0) -> dict:
    """The first alert of `kind` in the mission log, once it is there."""
    found = await flight.wait_for(
        "alert", timeout_s=timeout_s, where=lambda e: e["kind"] == kind, what=f"{kind!r} alert"
    )
    return found[0]


async def wait_until(condition: Callable[[], bool], what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"not {what} within {timeout_s} s")
        await asyncio.sleep(0.02)


def between(events: list[dict], first: dict, last: dict) -> list[dict]:
    """The events logged after `first` and before `last`."""
    return events[events.index(first) + 1 : events.index(last)]
