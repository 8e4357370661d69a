"""A virtual myCobot 280 on a pty, speaking the Atom serial protocol pymycobot uses.

Frames are ``FE FE LEN CMD DATA... FA`` (LEN = len(DATA) + 2); angles travel as
big-endian int16 of degrees x 100. It answers the commands avoidctl uses, moves its
joints toward the newest target at a speed-dependent rate (150 deg/s at speed 100), and
records everything it receives so tests can check what really reached the arm. Tests
can make it go silent, answer late or with the wrong command code, or vanish.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from avoidctl.devices.atom import (
    FOCUS_SERVO,
    GET_ANGLES,
    GET_FRESH_MODE,
    IS_POWER_ON,
    POWER_OFF,
    POWER_ON,
    RELEASE_ALL,
    SEND_ANGLES,
    SET_FRESH_MODE,
    STOP,
    decode_angles,
    encode,
    encode_angles,
    split_frames,
)
from avoidctl.devices.virtual.pty import PtyDevice

MAX_DEG_PER_S = 150.0
TICK_S = 0.005


@dataclass
class Received:
    time_s: float
    cmd: int
    data: bytes


@dataclass
class ArmState:
    angles: list[float] = field(default_factory=lambda: [0.0] * 6)
    target: list[float] | None = None
    speed: int = 0
    powered: bool = False
    servos_held: bool = True
    fresh_mode: int = 0


class VirtualMyCobot(PtyDevice):
    name = "virtual-mycobot"

    def __init__(self, *, angles: list[float] | None = None, link: Path | None = None) -> None:
        self.state = ArmState()
        if angles is not None:
            self.state.angles = list(angles)
        self.received: list[Received] = []
        self.silent = False
        self.late_s = 0.0
        self.wrong_code = False
        self._pending: list[tuple[float, bytes]] = []
        self._buffer = b""
        self._start = time.monotonic()
        self.lock = threading.Lock()
        super().__init__(link)

    def vanish(self) -> None:
        with self.lock:
            self.pty.unplug()

    def sent_targets(self) -> list[tuple[list[float], int]]:
        """Every send_angles received: (angles in degrees, speed)."""
        with self.lock:
            out = []
            for r in self.received:
                if r.cmd == SEND_ANGLES:
                    out.append((decode_angles(r.data), r.data[12]))
            return out

    def commands(self) -> list[int]:
        with self.lock:
            return [r.cmd for r in self.received]

    # the protocol
    def _handle(self, cmd: int, data: bytes) -> bytes:
        s = self.state
        if cmd == GET_ANGLES:
            return encode_angles(s.angles)
        if cmd == SEND_ANGLES and len(data) >= 13:
            s.target = decode_angles(data)
            s.speed = data[12]
        elif cmd == IS_POWER_ON:
            return bytes([1 if s.powered else 0])
        elif cmd == POWER_ON:
            s.powered = True
        elif cmd == POWER_OFF:
            s.powered = False
        elif cmd == STOP:
            s.target = None
        elif cmd == RELEASE_ALL:
            s.servos_held = False
        elif cmd == FOCUS_SERVO:
            s.servos_held = True
        elif cmd == SET_FRESH_MODE and data:
            s.fresh_mode = data[0]
        elif cmd == GET_FRESH_MODE:
            return bytes([s.fresh_mode])
        return b"\x01"

    def _move(self, dt: float) -> None:
        s = self.state
        if s.target is None or not s.powered or not s.servos_held:
            return
        step = MAX_DEG_PER_S * s.speed / 100 * dt
        s.angles = [
            a + max(-step, min(step, t - a)) for a, t in zip(s.angles, s.target, strict=True)
        ]

    def _serve(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            data = self.pty.read(TICK_S)
            now = time.monotonic()
            with self.lock:
                if data:
                    frames, self._buffer = split_frames(self._buffer + data)
                    for cmd, payload in frames:
                        self.received.append(Received(now - self._start, cmd, payload))
                        reply = self._handle(cmd, payload)
                        if not self.silent:
                            code = (cmd + 1) & 0xFF if self.wrong_code else cmd
                            self._pending.append((now + self.late_s, encode(code, reply)))
                due = [p for p in self._pending if p[0] <= now]
                self._pending = [p for p in self._pending if p[0] > now]
                for _, reply in due:
                    self.pty.write(reply)
                self._move(now - last)
            last = now
            if not self.pty.is_open:
                time.sleep(TICK_S)
