"""A seeded MAVLink fuzzer: hostile datagrams for a MAVLink endpoint on loopback.

Each datagram is one of: random bytes; a valid MAVLink 2 frame cut short; one with bits flipped
after its header; one with a wrong checksum; a valid frame from another system; a valid frame
that claims to come from the vehicle (system 1, component 1) with fields drawn at random, in
MAVLink 2 or 1. MAVLink has no authentication unless signing is on: a spoofed frame with a
good checksum is, to the receiver, the vehicle speaking.

Against the daemon the spoofed kinds are the ones it acts on (HEARTBEAT, MISSION_ACK,
COMMAND_ACK, MISSION_ITEM_REACHED, MISSION_CURRENT), with values biased towards the ones that
mean something (mode numbers, item 1, ACCEPTED). Against the simulator any message of the
dialect is fair game.
"""

from __future__ import annotations

import collections
import math
import random
import select
import socket
import struct
import threading
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

VEHICLE = (1, 1)
DAEMON_SPOOFS = (
    "HEARTBEAT",
    "MISSION_ACK",
    "COMMAND_ACK",
    "MISSION_ITEM_REACHED",
    "MISSION_CURRENT",
)
INTEGER_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}
SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e-45)
ARDUPILOT_ROVER_MODE_NUMBERS = (0, 4, 10, 11, 15)
ALLOWED_LOOPBACK = "127.0.0.1"
STREAMED_IDS = (
    float(mavlink.MAVLINK_MSG_ID_HOME_POSITION),
    float(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT),
    float(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT),
)
# The kinds of datagram and how often each is drawn.
DATAGRAM_KINDS = {
    "random_bytes": 3,
    "truncated": 2,
    "bit_flip": 2,
    "bad_crc": 2,
    "other_system": 2,
    "spoofed": 6,
    "spoofed_v1": 1,
}
VEHICLE_COMMANDS = (
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
    mavlink.MAV_CMD_DO_SET_MODE,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_MISSION_START,
    mavlink.MAV_CMD_DO_SET_MISSION_CURRENT,
    mavlink.MAV_CMD_DO_REPOSITION,
    mavlink.MAV_CMD_DO_CHANGE_SPEED,
    mavlink.MAV_CMD_DO_SET_HOME,
    mavlink.MAV_CMD_REQUEST_MESSAGE,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
)


class Fuzzer:
    """Draws hostile datagrams from one seeded generator.

    `spoof_types` are the message names sent as valid frames from the vehicle; None means any
    message of the dialect. `peer` is the (system, component) of the receiver, used as the
    target of spoofed answers; learn it with `learn_peer` from what the receiver sends.
    """

    def __init__(
        self,
        seed: int,
        spoof_types: tuple[str, ...] | None = DAEMON_SPOOFS,
        kinds: dict[str, int] | None = None,
    ) -> None:
        """`kinds` weighs the kinds of datagram (default DATAGRAM_KINDS)."""
        self.rng = random.Random(seed)
        self.peer = (0, 0)
        if spoof_types is None:
            self._classes = list(mavlink.mavlink_map.values())
        else:
            by_name = {cls.msgname: cls for cls in mavlink.mavlink_map.values()}
            self._classes = [by_name[name] for name in spoof_types]
        weights = DATAGRAM_KINDS if kinds is None else kinds
        self._kinds, self._weights = list(weights), list(weights.values())
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}

    def learn_peer(self, datagram: bytes, parser: mavlink.MAVLink) -> None:
        """Take the receiver's own ids from a frame it sent (its heartbeat, say)."""
        try:
            messages = parser.parse_buffer(datagram) or []
        except mavlink.MAVError:
            return
        for msg in messages:
            source = (msg.get_srcSystem(), msg.get_srcComponent())
            if msg.get_type() == "HEARTBEAT" and source != VEHICLE:
                self.peer = source

    def datagram(self) -> tuple[str, bytes]:
        """One hostile datagram and its kind."""
        kind = self.rng.choices(self._kinds, self._weights)[0]
        rng = self.rng
        if kind == "random_bytes":
            first = rng.choice((0xFD, 0xFE, rng.randrange(256)))  # sometimes a start marker
            return kind, bytes([first]) + rng.randbytes(rng.randrange(0, 300))
        if kind == "other_system":
            source = (rng.choice((2, 42, 255, rng.randrange(2, 256))), rng.randrange(256))
            return kind, self._frame(source)
        if kind == "spoofed_v1":
            return kind, self._frame(VEHICLE, mavlink1=True)
        frame = bytearray(self._frame(VEHICLE))
        if kind == "truncated":
            return kind, bytes(frame[: rng.randrange(1, len(frame))])
        if kind == "bit_flip":
            for _ in range(rng.randrange(1, 4)):
                index = rng.randrange(10, len(frame)) if len(frame) > 10 else len(frame) - 1
                frame[index] ^= 1 << rng.randrange(8)
            return kind, bytes(frame)
        if kind == "bad_crc":
            frame[-1] ^= rng.randrange(1, 256)
            return kind, bytes(frame)
        return kind, bytes(frame)

    def _frame(self, source: tuple[int, int], mavlink1: bool = False) -> bytes:
        """A valid frame of a random message from `source`."""
        encoder = self._encoders.get(source)
        if encoder is None:
            encoder = mavlink.MAVLink(None, srcSystem=source[0], srcComponent=source[1])
            self._encoders[source] = encoder
        while True:
            cls = self.rng.choice(self._classes)
            try:
                return cls(**self._fields(cls)).pack(encoder, force_mavlink1=mavlink1)
            except (struct.error, TypeError, ValueError, OverflowError):
                continue  # a value this field cannot carry: draw again

    def _fields(self, cls) -> dict:
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        fields = {}
        for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
            length = lengths[name]
            if kind == "char":
                size = self.rng.randrange(0, max(length, 1) + 1)
                fields[name] = bytes(self.rng.randrange(32, 127) for _ in range(size)).decode()
            elif length:
                fields[name] = [self._value(cls.msgname, name, kind) for _ in range(length)]
            else:
                fields[name] = self._value(cls.msgname, name, kind)
        return fields

    def _value(self, message: str, name: str, kind: str):
        rng = self.rng
        meaningful = _meaningful_values(message, name, self.peer)
        if meaningful and rng.random() < 0.7:
            return rng.choice(meaningful)
        if kind in ("float", "double"):
            if rng.random() < 0.2:
                return rng.choice(SPECIAL_FLOATS)
            return rng.gauss(0.0, 1e3)
        low, high = INTEGER_RANGES[kind]
        if rng.random() < 0.2:
            return rng.choice((low, high, 0, 1))
        return rng.randint(low, high)


def _meaningful_values(message: str, name: str, peer: tuple[int, int]) -> tuple:
    """Values of a field that the receiver acts on, to aim the spoofs."""
    if name == "target_system":
        return (0, peer[0])
    if name == "target_component":
        return (0, peer[1])
    table = {
        ("HEARTBEAT", "type"): (mavlink.MAV_TYPE_SURFACE_BOAT,),
        ("HEARTBEAT", "autopilot"): (mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,),
        ("HEARTBEAT", "base_mode"): (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
        ),
        ("HEARTBEAT", "custom_mode"): ARDUPILOT_ROVER_MODE_NUMBERS,
        ("MISSION_ACK", "type"): (mavlink.MAV_MISSION_ACCEPTED, mavlink.MAV_MISSION_DENIED),
        ("MISSION_ACK", "mission_type"): (mavlink.MAV_MISSION_TYPE_MISSION,),
        ("COMMAND_ACK", "command"): (
            mavlink.MAV_CMD_DO_SET_MODE,
            mavlink.MAV_CMD_MISSION_START,
            mavlink.MAV_CMD_DO_SET_MISSION_CURRENT,
        ),
        ("COMMAND_ACK", "result"): (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED),
        ("MISSION_ITEM_REACHED", "seq"): (0, 1, 2),
        ("MISSION_CURRENT", "seq"): (0, 1, 2),
        ("MISSION_CURRENT", "total"): (0, 1, 2),
        # For the simulator: the commands and parameters it acts on.
        ("COMMAND_LONG", "command"): VEHICLE_COMMANDS,
        ("COMMAND_INT", "command"): VEHICLE_COMMANDS,
        ("PARAM_SET", "param_id"): ("WP_SPEED", "CRUISE_SPEED", "WP_RADIUS", "SYSID_THISMAV"),
        ("SET_MODE", "base_mode"): (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,),
        ("SET_MODE", "custom_mode"): ARDUPILOT_ROVER_MODE_NUMBERS,
        ("MISSION_COUNT", "count"): (0, 1, 2, 3),
        ("MISSION_ITEM_INT", "seq"): (0, 1, 2),
        ("MISSION_ITEM_INT", "command"): (mavlink.MAV_CMD_NAV_WAYPOINT,),
    }
    if message in ("COMMAND_LONG", "COMMAND_INT") and name.startswith("param"):
        # Flags, and for the stream commands a message id and a 1 ms interval: every streamed
        # message of the vehicle's state gets packed again and again.
        return (0.0, 1.0, 2.0, math.nan, *STREAMED_IDS, 1000.0)
    return table.get((message, name), ())


class FuzzSender:
    """Sends `count` fuzzer datagrams to 127.0.0.1:`port` over about `duration_s`, on a
    thread, listening meanwhile to what the target sends back (to learn its ids)."""

    def __init__(self, fuzzer: Fuzzer, port: int, count: int, duration_s: float) -> None:
        self.fuzzer = fuzzer
        self.address = (ALLOWED_LOOPBACK, port)
        self.count = count
        self.duration_s = duration_s
        self.sent: collections.Counter[str] = collections.Counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mavlink-fuzzer", daemon=True)

    def start(self) -> FuzzSender:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10)

    def wait(self, timeout_s: float) -> None:
        self._thread.join(timeout_s)

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    def _run(self) -> None:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        interval_s = self.duration_s / self.count
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind((ALLOWED_LOOPBACK, 0))
            next_s = time.monotonic()
            for _ in range(self.count):
                if self._stop.is_set():
                    return
                kind, data = self.fuzzer.datagram()
                sock.sendto(data, self.address)
                self.sent[kind] += 1
                next_s += interval_s
                _drain(sock, max(next_s - time.monotonic(), 0.0), parser, self.fuzzer.learn_peer)


def _drain(sock: socket.socket, wait_s: float, parser, learn: Callable) -> None:
    """Read what the target sent us for up to wait_s."""
    deadline = time.monotonic() + wait_s
    while True:
        remaining = deadline - time.monotonic()
        readable, _, _ = select.select([sock], [], [], max(remaining, 0.0))
        if not readable:
            return
        try:
            data = sock.recv(65535)
        except OSError:
            return  # ICMP port unreachable from a target that closed: nothing to read
        learn(data, parser)
