"""The vehicle's side of the MAVLink mission protocol: upload, download, clear.

Upload: MISSION_COUNT → (MISSION_REQUEST_INT → MISSION_ITEM_INT)×count → MISSION_ACK. The
vehicle drives the exchange: it requests each item, re-requests after a silence, and gives up
with MISSION_ACK OPERATION_CANCELLED. Download is stateless: MISSION_REQUEST_LIST is answered
with MISSION_COUNT and each MISSION_REQUEST(_INT) with its item. Only MISSION_TYPE_MISSION is
stored; fence and rally lists are reported empty, and uploading a non-empty one is UNSUPPORTED.

Pure: it takes decoded messages and a wall-clock time and returns the messages to send.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from asv_agent.sim.mission import MissionItem

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
ALL_TYPES = mavlink.MAV_MISSION_TYPE_ALL

ITEM_TIMEOUT_S = 1.0  # silence before an item is requested again
MAX_RETRIES = 5  # requests of one item before the upload is cancelled
STALLED_UPLOAD_FORGET_S = 30.0  # a stalled (fault-injected) upload is dropped after this


class MissionStore(Protocol):
    """What the protocol needs from the vehicle."""

    def download_items(self) -> tuple[MissionItem, ...]:
        """The items as a ground station downloads them."""
        ...

    def accept_upload(self, items: tuple[MissionItem, ...]) -> int:
        """Check and install an uploaded mission; returns a MAV_MISSION_RESULT."""
        ...

    def clear_mission(self) -> None: ...

    def should_stall_upload(self) -> bool:
        """Whether the upload-timeout fault swallows this upload."""
        ...


@dataclass
class _Upload:
    peer: tuple[int, int]  # the ground station's (system, component)
    count: int
    stalled: bool
    last_activity_s: float
    items: list[MissionItem] = field(default_factory=list)
    retries: int = 0

    @property
    def next_seq(self) -> int:
        return len(self.items)


class MissionProtocol:
    """Serves one vehicle's mission to any number of ground stations."""

    def __init__(self, store: MissionStore) -> None:
        self._store = store
        self._upload: _Upload | None = None
        # Last finished upload, so that a re-sent final item (our ACK was lost) is ACKed again.
        self._last_result: tuple[tuple[int, int], int, int] | None = None  # peer, last seq, ack
        self.uploads_started = 0
        self.uploads_stalled = 0
        self.uploads_cancelled = 0

    @property
    def upload_in_progress(self) -> bool:
        return self._upload is not None

    def reset(self) -> None:
        """Forget every exchange in progress (a reboot)."""
        self._upload = None
        self._last_result = None

    def handle(self, msg, now_s: float) -> list:
        """Answer one mission-protocol message addressed to this vehicle."""
        kind = msg.get_type()
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = int(getattr(msg, "mission_type", MISSION))
        if kind == "MISSION_COUNT":
            return self._on_count(peer, int(msg.count), mission_type, now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(peer, msg, now_s)
        if kind == "MISSION_REQUEST_LIST":
            count = len(self._store.download_items()) if mission_type == MISSION else 0
            return [mavlink.MAVLink_mission_count_message(*peer, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(peer, int(msg.seq), mission_type, kind == "MISSION_REQUEST")
        if kind == "MISSION_CLEAR_ALL":
            if mission_type in (MISSION, ALL_TYPES):
                self._store.clear_mission()
            return [_ack(peer, mavlink.MAV_MISSION_ACCEPTED, mission_type)]
        return []  # MISSION_ACK from a ground station ends a download: nothing to do

    def poll(self, now_s: float) -> list:
        """Re-request an item after a silence, or cancel an upload that stays silent."""
        upload = self._upload
        if upload is None:
            return []
        idle_s = now_s - upload.last_activity_s
        if upload.stalled:
            if idle_s > STALLED_UPLOAD_FORGET_S:
                self._upload = None
            return []
        if idle_s < ITEM_TIMEOUT_S:
            return []
        if upload.retries >= MAX_RETRIES:
            self._upload = None
            self.uploads_cancelled += 1
            return [_ack(upload.peer, mavlink.MAV_MISSION_OPERATION_CANCELLED, MISSION)]
        upload.retries += 1
        upload.last_activity_s = now_s
        return [_request(upload.peer, upload.next_seq)]

    def _on_count(self, peer: tuple[int, int], count: int, mission_type: int, now_s: float):
        if mission_type != MISSION:
            result = mavlink.MAV_MISSION_ACCEPTED if count == 0 else mavlink.MAV_MISSION_UNSUPPORTED
            return [_ack(peer, result, mission_type)]
        if self._upload is not None and self._upload.peer != peer and not self._upload.stalled:
            return [_ack(peer, mavlink.MAV_MISSION_DENIED, mission_type)]  # busy with another
        self._upload = None
        self._last_result = None
        if count == 0:
            self._store.clear_mission()
            return [_ack(peer, mavlink.MAV_MISSION_ACCEPTED, mission_type)]
        self.uploads_started += 1
        stalled = self._store.should_stall_upload()
        self.uploads_stalled += stalled
        self._upload = _Upload(peer=peer, count=count, stalled=stalled, last_activity_s=now_s)
        # A stalled upload still asks for item 0, then never answers again.
        return [_request(peer, 0)]

    def _on_item(self, peer: tuple[int, int], msg, now_s: float) -> list:
        seq = int(msg.seq)
        upload = self._upload
        if upload is None or upload.peer != peer:
            last = self._last_result
            if last is not None and last[0] == peer and last[1] == seq:
                return [_ack(peer, last[2], MISSION)]
            return []
        if upload.stalled:
            upload.last_activity_s = now_s
            return []
        if int(getattr(msg, "mission_type", MISSION)) != MISSION:
            return [_ack(peer, mavlink.MAV_MISSION_INVALID, MISSION)]
        upload.last_activity_s = now_s
        upload.retries = 0
        if seq != upload.next_seq:  # a duplicate or one out of order: ask for the right one
            return [_request(peer, upload.next_seq)]
        upload.items.append(MissionItem.from_message(msg))
        if upload.next_seq < upload.count:
            return [_request(peer, upload.next_seq)]
        self._upload = None
        result = self._store.accept_upload(tuple(upload.items))
        self._last_result = (peer, upload.count - 1, result)
        return [_ack(peer, result, MISSION)]

    def _on_request(self, peer: tuple[int, int], seq: int, mission_type: int, legacy: bool):
        items = self._store.download_items() if mission_type == MISSION else ()
        if not 0 <= seq < len(items):
            return [_ack(peer, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
        item = items[seq]
        if legacy:
            return [
                mavlink.MAVLink_mission_item_message(
                    *peer, item.seq, item.frame, item.command, item.current, item.autocontinue,
                    item.param1, item.param2, item.param3, item.param4,
                    item.lat_deg, item.lon_deg, item.z, mission_type,
                )
            ]  # fmt: skip
        return [
            mavlink.MAVLink_mission_item_int_message(
                *peer, item.seq, item.frame, item.command, item.current, item.autocontinue,
                item.param1, item.param2, item.param3, item.param4,
                item.x, item.y, item.z, mission_type,
            )
        ]  # fmt: skip


def _ack(peer: tuple[int, int], result: int, mission_type: int):
    return mavlink.MAVLink_mission_ack_message(*peer, result, mission_type)


def _request(peer: tuple[int, int], seq: int):
    return mavlink.MAVLink_mission_request_int_message(*peer, seq, MISSION)
