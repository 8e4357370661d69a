"""The myCobot 280 through pymycobot's own ``MyCobot280`` class.

pymycobot's synchronous calls retry: a silent arm blocks a call ~1.5 s and receives the
command three times, and a reply later than 0.5 s causes a second send. So after
``MyCobot280`` has opened the port, every command here is written once (``_async``) and
its reply is read by this adapter from the port itself: a move is never sent twice, a
frame never waits on the arm, and a stale reply can never be taken for another one.
The arm counts as lost when a command has gone unanswered for ``reply_timeout_s``.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Protocol

from avoidctl.devices import atom
from avoidctl.errors import InputError, Problem
from avoidctl.step.curve import Joints
from avoidctl.step.envelope import Command

HEARTBEAT_S = 1.0
REACH_TOLERANCE_DEG = 1.0


class ArmLost(Exception):
    """The arm stopped answering, vanished, or reports its power off."""


class Arm(Protocol):
    """What the loop needs of an arm; moves to neutral are streamed by the caller through
    the envelope like any other target."""

    port: str | None

    def open(self) -> None: ...
    def connect(self) -> Joints | None: ...
    def send(self, command: Command) -> None: ...
    def check(self) -> None: ...
    def halt(self) -> None: ...
    def wait_until(self, target: Joints) -> None: ...
    def close(self) -> None: ...


class NoArm:
    """``--arm none``: the pipeline runs and logs its targets, nothing moves."""

    port: str | None = None

    def open(self) -> None:
        pass

    def connect(self) -> Joints | None:
        return None

    def send(self, command: Command) -> None:
        pass

    def check(self) -> None:
        pass

    def halt(self) -> None:
        pass

    def wait_until(self, target: Joints) -> None:
        pass

    def close(self) -> None:
        pass


class MyCobotArm:
    def __init__(
        self,
        port: str,
        baud: int = 1_000_000,
        *,
        reply_timeout_s: float = 1.0,
        reach_timeout_s: float = 15.0,
    ) -> None:
        self.port: str | None = port
        self.baud = baud
        self.reply_timeout_s = reply_timeout_s
        self.reach_timeout_s = reach_timeout_s
        self._mc: Any = None
        self._buffer = b""
        self._pending: list[tuple[int, float]] = []  # (cmd, time sent), oldest first
        self._last: Command | None = None
        self._last_write = 0.0
        self._heard = b""  # the first bytes to arrive, while no reply frame has
        self._answered = False  # a reply frame has arrived

    # --- writing once, reading replies ourselves ------------------------------------
    def _write(self, cmd: int, call: Any) -> None:
        try:
            call()
        except Exception as exc:  # a vanished port raises OSError or SerialException
            raise ArmLost(f"cannot write to the arm on {self.port}: {exc}") from None
        now = time.monotonic()
        self._pending.append((cmd, now))
        self._last_write = now

    def _mesg(self, cmd: int, *args: Any) -> None:
        self._write(cmd, lambda: self._mc._mesg(cmd, *args, has_reply=True, _async=True))

    def _drain(self) -> list[tuple[int, bytes]]:
        try:
            port = self._mc._serial_port
            waiting = port.in_waiting
            data = port.read(waiting) if waiting else b""
        except Exception as exc:
            raise ArmLost(f"cannot read from the arm on {self.port}: {exc}") from None
        if data and not self._answered and len(self._heard) < 64:
            self._heard += data[: 64 - len(self._heard)]
        frames, self._buffer = atom.split_frames(self._buffer + data)
        self._answered = self._answered or bool(frames)
        replies = []
        for cmd, payload in frames:
            index = next((i for i, (c, _) in enumerate(self._pending) if c == cmd), None)
            if index is None:  # a reply to nothing pending: not ours to take
                continue
            del self._pending[index]
            replies.append((cmd, payload))
            if cmd == atom.IS_POWER_ON and payload[:1] == b"\x00":
                raise ArmLost("the arm reports its power is off")
        return replies

    def _await(self, cmd: int, timeout_s: float) -> bytes:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for code, payload in self._drain():
                if code == cmd:
                    return payload
            time.sleep(0.005)
        hint = ""
        if not self._answered and self._heard:
            hint = (
                f"; what arrives on that port is not the arm's protocol ({self._heard[:24]!r}"
                "...): is it the sensor's? Give the arm's port with --arm and the "
                "Arduino's with --sensor"
            )
        raise ArmLost(f"the arm on {self.port} does not answer (command 0x{cmd:02X}){hint}")

    def _request(self, cmd: int, *args: Any) -> bytes:
        self._mesg(cmd, *args)
        return self._await(cmd, self.reply_timeout_s)

    # --- the interface --------------------------------------------------------------
    def open(self) -> None:
        """Open the port through pymycobot's MyCobot280 (a port that is not there is the
        user's input to fix: exit 2, before anything is written or moved)."""
        import serial
        from pymycobot import MyCobot280

        try:
            self._mc = MyCobot280(self.port, self.baud)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InputError(
                Problem(
                    f"cannot open the arm port: {exc}; give --arm PORT, or --arm none to run "
                    "without an arm",
                    source=self.port,
                    field="--arm",
                )
            ) from None
        self._mc._serial_port.write_timeout = 0.05

    def connect(self) -> Joints | None:
        """Power on, hold the servos, fresh mode; where the arm is now."""
        self._request(atom.POWER_ON)
        self._request(atom.FOCUS_SERVO, 0)
        self._request(atom.SET_FRESH_MODE, 1)
        a = self.angles()
        return (a[0], a[1], a[2], a[3], a[4], a[5])

    def send(self, command: Command) -> None:
        """One ``send_angles`` of an enveloped target, only when it changed."""
        if command == self._last:
            return
        self._write(
            atom.SEND_ANGLES,
            lambda: self._mc.send_angles(list(command.target), command.speed, _async=True),
        )
        self._last = command

    def check(self) -> None:
        """Take the replies that arrived; raise ArmLost when one is overdue. A heartbeat
        (is_power_on) keeps this honest while no move is being sent."""
        self._drain()
        now = time.monotonic()
        if self._pending and now - self._pending[0][1] > self.reply_timeout_s:
            cmd = self._pending[0][0]
            raise ArmLost(
                f"the arm stopped answering: no reply to command 0x{cmd:02X} "
                f"for {self.reply_timeout_s:g} s"
            )
        if not self._pending and now - self._last_write > HEARTBEAT_S:
            self._mesg(atom.IS_POWER_ON)

    def angles(self) -> list[float]:
        return atom.decode_angles(self._request(atom.GET_ANGLES))

    def release(self) -> None:
        """Let the servos go limp, for hand-guiding (only ever after a confirmation, and
        always followed by ``hold``)."""
        self._request(atom.RELEASE_ALL)

    def hold(self) -> None:
        """Hold all servos again where they are."""
        self._request(atom.FOCUS_SERVO, 0)

    def halt(self) -> None:
        """Stop the current motion where it is (servos stay powered and held)."""
        self._request(atom.STOP)
        self._last = None

    def wait_until(self, target: Joints) -> None:
        """Wait until the arm is at ``target`` (within 1 degree), reading its angles."""
        deadline = time.monotonic() + self.reach_timeout_s
        while time.monotonic() < deadline:
            self._drain()
            off = max(abs(a - t) for a, t in zip(self.angles(), target, strict=True))
            if off <= REACH_TOLERANCE_DEG:
                return
            time.sleep(0.1)
        raise ArmLost(f"the arm did not reach {list(target)} within {self.reach_timeout_s:g} s")

    def close(self) -> None:
        if self._mc is not None:
            with contextlib.suppress(Exception):
                self._mc._serial_port.close()
            self._mc = None
