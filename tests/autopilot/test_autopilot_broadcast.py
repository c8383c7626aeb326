"""Event fan-out: every consumer sees every event; a slow one loses the oldest; close ends all."""

from __future__ import annotations

from asv_agent.autopilot.broadcast import Broadcast


async def test_every_consumer_sees_the_events_published_after_it_subscribed():
    events: Broadcast[int] = Broadcast()
    events.publish(0)  # nobody listens yet
    first, second = events.subscribe(), events.subscribe()
    for n in (1, 2, 3):
        events.publish(n)
    events.close()
    assert [n async for n in first] == [1, 2, 3]
    assert [n async for n in second] == [1, 2, 3]


async def test_a_consumer_that_falls_behind_loses_the_oldest_events():
    events: Broadcast[int] = Broadcast(maxsize=3)
    consumer = events.subscribe()
    for n in range(10):
        events.publish(n)
    events.close()
    assert [n async for n in consumer] == [8, 9]  # the close marker takes the third slot


async def test_subscribing_after_close_yields_nothing():
    events: Broadcast[str] = Broadcast()
    events.close()
    assert [item async for item in events.subscribe()] == []
