"""Fan-out of events to any number of `async for` consumers."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Generic, TypeVar

T = TypeVar("T")


class Broadcast(Generic[T]):
    """Each consumer gets its own bounded queue: one that falls behind loses its oldest
    events, never blocks the publisher. Every consumer's iteration ends on close()."""

    def __init__(self, maxsize: int = 256) -> None:
        self._maxsize = maxsize
        self._queues: set[asyncio.Queue[T | None]] = set()
        self._closed = False

    def publish(self, item: T) -> None:
        for queue in self._queues:
            _put_dropping_oldest(queue, item)

    def close(self) -> None:
        self._closed = True
        for queue in self._queues:
            _put_dropping_oldest(queue, None)

    def subscribe(self) -> AsyncIterator[T]:
        """The events published from now on."""
        queue: asyncio.Queue[T | None] = asyncio.Queue(self._maxsize)
        if self._closed:
            queue.put_nowait(None)
        else:
            self._queues.add(queue)
        return self._drain(queue)

    async def _drain(self, queue: asyncio.Queue[T | None]) -> AsyncIterator[T]:
        try:
            while (item := await queue.get()) is not None:
                yield item
        finally:
            self._queues.discard(queue)


def _put_dropping_oldest(queue: asyncio.Queue, item: object) -> None:
    if queue.full():
        queue.get_nowait()
    queue.put_nowait(item)
