"""Has the vehicle reached the last target? What it said, what it did, and where it is.

Pure: the link feeds a `Target` what it hears (MISSION_ITEM_REACHED, the current mission
item) and asks it with the boat's position. A `Target` is made when the vehicle holds the new
mission, so reports about the previous one, where every ArduPilot waypoint is also item 1, do
not count.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from asv_agent.autopilot.interface import ReachedEvent, ReachSource
from asv_agent.geodesy import distance_m


@dataclass
class Target:
    """The last commanded target: an uploaded waypoint, or a goto point (no mission item)."""

    lat_deg: float
    lon_deg: float
    is_goto: bool
    current_seq: int | None = None  # the item the vehicle was last reported working on
    item_reached: set[int] = field(default_factory=set)  # seqs of MISSION_ITEM_REACHED
    progress_reached: set[int] = field(default_factory=set)  # seqs the vehicle moved past

    def on_item_reached(self, seq: int) -> None:
        self.item_reached.add(seq)

    def on_current(self, seq: int) -> None:
        """The vehicle's current item: moving on from item a to b means a … b-1 were reached.
        A goto target is no mission item, so the mission's progress says nothing about it."""
        if self.is_goto:
            return
        if self.current_seq is not None and seq > self.current_seq:
            self.progress_reached.update(range(self.current_seq, seq))
        self.current_seq = seq

    def distance_m(self, position_deg: tuple[float, float] | None) -> float | None:
        if position_deg is None:
            return None
        return distance_m(*position_deg, self.lat_deg, self.lon_deg)

    def reached(
        self,
        seq: int | None,
        position_deg: tuple[float, float] | None,
        fallback_distance_m: float | None = None,
    ) -> ReachedEvent | None:
        """Whether item `seq` (None: the goto point) is reached, and how we know; None if not.

        The vehicle's word first, then its progress, then our GPS fallback."""
        distance = self.distance_m(position_deg)
        if seq is not None and seq in self.item_reached:
            return ReachedEvent(seq, ReachSource.MISSION_ITEM_REACHED, distance)
        if seq is None and self.is_goto and self.item_reached:
            # ArduPilot Rover sends MISSION_ITEM_REACHED(0) at a GUIDED destination.
            return ReachedEvent(None, ReachSource.MISSION_ITEM_REACHED, distance)
        if seq is not None and seq in self.progress_reached:
            return ReachedEvent(seq, ReachSource.MISSION_PROGRESS, distance)
        if fallback_distance_m is None or distance is None or distance > fallback_distance_m:
            return None
        return ReachedEvent(seq, ReachSource.DISTANCE, distance)
