"""A virtual myCobot 280 on a pty, speaking the Atom serial protocol pymycobot uses.

Frames are ``FE FE LEN CMD DATA... FA`` (LEN = len(DATA) + 2); angles travel as
big-endian int16 of degrees x 100. It answers the commands avoidctl uses and the health
queries (firmware version, power, angles, servo connection, temperatures, voltages,
error information) in the layouts the 280's firmware answers them and pymycobot parses;
a command it does not know gets no answer, as from a firmware without it. Each joint
moves toward its target at the commanded speed (speed % of 150 deg/s), and everything
received is recorded so tests can check what really reached the arm.

It fails as a real 280 does, from tests (the attributes) or from ``sim mycobot
--fault`` (``apply_fault``): silent (an unpowered Atom, or a cable off: pymycobot's calls
give -1), late, the wrong command code, vanished, angles with no data (the M5 off its
Transponder screen), an old firmware's fixed angles, a joint beyond the 280's range, a
servo that is not connected, a hot servo, an error code, and its port held by another.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from avoidctl.devices import atom
from avoidctl.devices.virtual.pty import PtyDevice
from avoidctl.errors import InputError, Problem

MAX_DEG_PER_S = 150.0
TICK_S = 0.005
FIRMWARE_VERSION = 7.3  # the Atom firmware whose joint ranges pymycobot's robot_info gives
# what an old Atom firmware answers to get_angles, however the arm stands
STALE_ANGLES = [180.08, 180.08, -180.08, 180.08, 180.08, 180.08]
BEYOND_RANGE_J1 = 178.0  # the 280's J1 reaches +-168
HOT_C = 72  # a servo past the 65 degC the default profile allows
HOT_AFTER_S = 10.0
FAULTS = (
    "empty-angles",
    "minus-one",
    "stale-firmware",
    "out-of-range",
    "silent-after:S",
    "servo-hot[:S]",
    "busy",
)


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
    temps_c: list[int] = field(default_factory=lambda: [34, 37, 36, 33, 32, 31])
    voltages_dv: list[int] = field(default_factory=lambda: [78, 78, 77, 77, 78, 78])

    def moving(self) -> bool:
        return (
            self.target is not None
            and self.powered
            and self.servos_held
            and self.speed > 0
            and self.angles != self.target
        )


class VirtualMyCobot(PtyDevice):
    name = "virtual-mycobot"

    def __init__(self, *, angles: list[float] | None = None, link: Path | None = None) -> None:
        self.state = ArmState()
        if angles is not None:
            self.state.angles = list(angles)
        self.received: list[Received] = []
        self.silent = False  # answers nothing
        self.late_s = 0.0  # every answer this late
        self.wrong_code = False  # answers with the next command's code
        self.empty_angles = False  # get_angles answered with no angle in it
        self.stale_firmware = False  # get_angles answers STALE_ANGLES
        self.silent_after_s: float | None = None  # silent from this long after start
        self.hot_after_s: float | None = None  # J2 reads HOT_C from this long after start
        self.error_code = 0  # what get_error_information answers
        self.unplugged_servo: int | None = None  # this joint's servo does not answer the Atom
        self._holder = -1  # the port opened and locked, as another program would (busy)
        self._pending: list[tuple[float, bytes]] = []
        self._buffer = b""
        self._start = time.monotonic()
        self.lock = threading.Lock()
        super().__init__(link)

    def vanish(self) -> None:
        with self.lock:
            self.pty.unplug()

    def hold_port(self) -> None:
        """Open the port and take its lock, as another program holding it would: a
        second opener that asks for the lock finds it taken, by this process."""
        self._holder = os.open(self.pty.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        fcntl.flock(self._holder, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def stop(self) -> None:
        if self._holder >= 0:
            with contextlib.suppress(OSError):
                os.close(self._holder)
            self._holder = -1
        super().stop()

    def sent_targets(self) -> list[tuple[list[float], int]]:
        """Every send_angles received: (angles in degrees, speed)."""
        with self.lock:
            out = []
            for r in self.received:
                if r.cmd == atom.SEND_ANGLES:
                    out.append((atom.decode_angles(r.data), r.data[12]))
            return out

    def commands(self) -> list[int]:
        with self.lock:
            return [r.cmd for r in self.received]

    # the protocol
    def _handle(self, cmd: int, data: bytes, since_start_s: float) -> bytes | None:
        """The reply's data to one command, or None: a command it does not know."""
        s = self.state
        if cmd == atom.GET_ANGLES:
            if self.empty_angles:
                return b""
            return atom.encode_angles(STALE_ANGLES if self.stale_firmware else s.angles)
        if cmd == atom.SEND_ANGLES and len(data) >= 13:
            s.target, s.speed = atom.decode_angles(data), data[12]
        elif cmd == atom.SEND_ANGLE and len(data) >= 4:
            joint, angle, speed = atom.decode_angle(data)
            if 1 <= joint <= 6:
                s.target = list(s.target if s.target is not None else s.angles)
                s.target[joint - 1], s.speed = angle, speed
        elif cmd == atom.IS_MOVING:
            return bytes([s.moving()])
        elif cmd == atom.IS_POWER_ON:
            return bytes([s.powered])
        elif cmd == atom.POWER_ON:
            s.powered = True
        elif cmd == atom.POWER_OFF:
            s.powered = False
        elif cmd == atom.STOP:
            s.target = None
        elif cmd == atom.RELEASE_ALL:
            s.servos_held = False
        elif cmd == atom.FOCUS_SERVO:
            s.servos_held = True
        elif cmd == atom.SET_FRESH_MODE and data:
            s.fresh_mode = data[0]
        elif cmd == atom.GET_FRESH_MODE:
            return bytes([s.fresh_mode])
        elif cmd == atom.SOFTWARE_VERSION:
            return bytes([round(FIRMWARE_VERSION * 10)])
        elif cmd == atom.GET_ERROR_INFO:
            return bytes([self.error_code])
        elif cmd == atom.IS_ALL_SERVO_ENABLE:
            return bytes([self.unplugged_servo is None])
        elif cmd == atom.IS_SERVO_ENABLE and data:
            return bytes([data[0], data[0] != self.unplugged_servo])
        elif cmd == atom.GET_SERVO_TEMPS:
            temps = list(s.temps_c)
            if self.hot_after_s is not None and since_start_s >= self.hot_after_s:
                temps[1] = max(temps[1], HOT_C)
            return bytes(temps)
        elif cmd == atom.GET_SERVO_VOLTAGES:
            return bytes(s.voltages_dv)
        else:
            return None
        return b"\x01"

    def _move(self, dt: float) -> None:
        s = self.state
        if not s.moving() or s.target is None:
            return
        step = MAX_DEG_PER_S * s.speed / 100 * dt
        s.angles = [
            a + max(-step, min(step, t - a)) for a, t in zip(s.angles, s.target, strict=True)
        ]

    def _serve(self) -> None:
        began = last = time.monotonic()
        while not self._stop.is_set():
            data = self.pty.read(TICK_S)
            now = time.monotonic()
            with self.lock:
                if self.silent_after_s is not None and now - began >= self.silent_after_s:
                    self.silent = True
                if data:
                    frames, self._buffer = atom.split_frames(self._buffer + data)
                    for cmd, payload in frames:
                        self.received.append(Received(now - self._start, cmd, payload))
                        reply = self._handle(cmd, payload, now - began)
                        if reply is not None and not self.silent:
                            code = (cmd + 1) & 0xFF if self.wrong_code else cmd
                            self._pending.append((now + self.late_s, atom.encode(code, reply)))
                due = [p for p in self._pending if p[0] <= now]
                self._pending = [p for p in self._pending if p[0] > now]
                for _, reply in due:
                    self.pty.write(reply)
                self._move(now - last)
            last = now
            if not self.pty.is_open:
                time.sleep(TICK_S)


def apply_fault(device: VirtualMyCobot, spec: str) -> None:
    """Make ``device`` fail as ``--fault SPEC`` says (one of FAULTS); a spec it does not
    know is the user's input to fix."""
    name, _, arg = spec.partition(":")
    seconds = _seconds(spec, arg) if name in ("silent-after", "servo-hot") else None
    if name == "empty-angles" and not arg:
        device.empty_angles = True
    elif name == "minus-one" and not arg:
        device.silent = True
    elif name == "stale-firmware" and not arg:
        device.stale_firmware = True
    elif name == "out-of-range" and not arg:
        device.state.angles[0] = BEYOND_RANGE_J1
    elif name == "silent-after" and seconds is not None:
        device.silent_after_s = seconds
    elif name == "servo-hot":
        device.hot_after_s = HOT_AFTER_S if seconds is None else seconds
    elif name == "busy" and not arg:
        device.hold_port()
    else:
        raise InputError(
            Problem(f"unknown fault {spec!r}; one of {', '.join(FAULTS)}", field="--fault")
        )


def _seconds(spec: str, arg: str) -> float | None:
    if not arg:
        return None
    try:
        value = float(arg)
    except ValueError:
        value = -1.0
    if not 0 <= value < float("inf"):
        raise InputError(Problem(f"{spec!r}: S must be seconds, 0 or more", field="--fault"))
    return value
