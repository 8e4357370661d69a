"""The myCobot 280 through pymycobot's own ``MyCobot280`` class.

pymycobot's synchronous calls retry: a silent arm blocks a call ~1.5 s and receives the
command three times, and a reply later than 0.5 s causes a second send. So after
``MyCobot280`` has opened the port, every command here is written once (``_async``) and
its reply is read by this adapter from the port itself: a move is never sent twice, a
frame never waits on the arm, and a stale reply can never be taken for another one.
The arm counts as lost when a command has gone unanswered for ``reply_timeout_s``.

Before anything moves, ``health`` reads what the firmware answers (version, power,
angles, servos, temperatures, voltages, error information) and turns each failure users
of the 280 meet into one line with its fix; connect refuses an arm that fails one. While
the loop runs, ``poll_health`` asks again once a second without waiting for the answer;
with ``measure``, it asks the angles each frame too, and ``take_measured`` hands them over
as they come (for ROS 2's /joint_states).
"""

from __future__ import annotations

import contextlib
import os
import time
from typing import Any, Protocol

from avoidctl.devices import atom
from avoidctl.devices.arm_findings import (
    M5_SCREEN,
    angles_finding,
    error_finding,
    servos_finding,
    span,
    temperature_finding,
)
from avoidctl.devices.health import Finding
from avoidctl.errors import InputError, Problem
from avoidctl.step.curve import Joints
from avoidctl.step.envelope import Command

HEARTBEAT_S = 1.0
HEALTH_POLL_S = 1.0  # at most one round of health queries a second while the loop runs
REACH_TOLERANCE_DEG = 1.0
MAX_SERVO_TEMP_C = 65.0
# the polled answers judged by poll_health (the power state is, as the heartbeat's, by _drain)
JUDGED = (atom.GET_ERROR_INFO, atom.GET_SERVO_TEMPS)
NOT_ANSWERING = (
    "it is not powered or not answering (pymycobot gives -1): switch it on, check its cable "
    "and the baud (--arm-baud 1000000 on the Pi's /dev/ttyAMA0; on a 280 M5, 115200 with "
    "its screen on Transponder -> USB UART)"
)


Measured = tuple[float, list[float]]  # when they were asked for (monotonic s), degrees


class ArmLost(Exception):
    """The arm stopped answering, vanished, or reports its power off."""


class _NoReply(ArmLost):
    """A command went unanswered (the port itself still works)."""


class ArmFault(Exception):
    """The arm answers, but with something it must not be driven with: a joint beyond the
    280's range, an old firmware's angles, no angles, a hot or faulty servo. Raised by
    connect before anything has moved, or by the health poll mid-run, when the arm can
    still halt and go back to neutral, held."""

    def __init__(self, finding: Finding) -> None:
        super().__init__(finding.line())
        self.finding = finding


class Arm(Protocol):
    """What the loop needs of an arm; moves to neutral are streamed by the caller through
    the envelope like any other target."""

    port: str | None

    def open(self) -> None: ...
    def connect(self) -> Joints | None: ...
    def send(self, command: Command) -> None: ...
    def check(self) -> None: ...
    def poll_health(self) -> None: ...
    def take_measured(self) -> Measured | None: ...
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

    def poll_health(self) -> None:
        pass

    def take_measured(self) -> Measured | None:
        return None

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
        max_servo_temp_c: float = MAX_SERVO_TEMP_C,
        measure: bool = False,
    ) -> None:
        self.port: str | None = port
        self.measure = measure
        self.baud = baud
        self.reply_timeout_s = reply_timeout_s
        self.reach_timeout_s = reach_timeout_s
        self.max_servo_temp_c = max_servo_temp_c
        self._mc: Any = None
        self._lock = -1  # the port's descriptor holding its lock (port_lock)
        self._polled: tuple[int, ...] = ()  # the health queries this firmware answers
        self._arrived: dict[int, bytes] = {}  # polled replies not yet judged
        self._next_poll = 0.0
        self._angles: list[float] = []  # as health read them
        self._measured: Measured | None = None  # asked for by poll_health, not yet taken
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

    def _drain(self, awaiting: int | None = None) -> list[tuple[int, bytes]]:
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
            asked_at = self._pending.pop(index)[1]
            replies.append((cmd, payload))
            if cmd == atom.GET_ANGLES and len(payload) >= 12:
                self._measured = (asked_at, atom.decode_angles(payload))
            if cmd == awaiting:
                continue
            if cmd == atom.IS_POWER_ON and payload[:1] == b"\x00":
                raise ArmLost("the arm reports its power is off")
            if cmd in JUDGED:
                self._arrived[cmd] = payload
        return replies

    def _await(self, cmd: int, timeout_s: float) -> bytes:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for code, payload in self._drain(cmd):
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
        elif not self._answered:
            hint = f": {NOT_ANSWERING}"
        raise _NoReply(f"the arm on {self.port} does not answer (command 0x{cmd:02X}){hint}")

    def _request(self, cmd: int, *args: Any) -> bytes:
        self._mesg(cmd, *args)
        return self._await(cmd, self.reply_timeout_s)

    def _ask(self, cmd: int, *args: Any) -> bytes | None:
        """A query that a firmware may not have: its reply, or None when none came."""
        self._mesg(cmd, *args)
        try:
            return self._await(cmd, self.reply_timeout_s)
        except _NoReply:
            self._pending = [(c, t) for c, t in self._pending if c != cmd]
            return None

    # --- the interface --------------------------------------------------------------
    def open(self) -> None:
        """Take the port's lock, then open it through pymycobot's MyCobot280 (a port that
        is not there, or that another process holds, is the user's input to fix: exit 2,
        before anything is written or moved)."""
        import serial
        from pymycobot import MyCobot280

        from avoidctl.devices.port_lock import lock_port

        port = str(self.port)
        try:
            self._lock = lock_port(port, "--arm")
            self._mc = MyCobot280(port, self.baud)
        except (serial.SerialException, OSError, ValueError) as exc:
            self._unlock()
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
        """Power on, check the arm's health (ArmFault on the first failure, before
        anything moves), hold the servos, fresh mode; where the arm is now."""
        self._request(atom.POWER_ON)
        failed = next((f for f in self.health() if not f.ok), None)
        if failed is not None:
            raise ArmFault(failed)
        self._request(atom.FOCUS_SERVO, 0)
        self._request(atom.SET_FRESH_MODE, 1)
        a = self._angles
        return (a[0], a[1], a[2], a[3], a[4], a[5])

    def health(self, powered: bool = True) -> list[Finding]:
        """What the firmware answers, one finding per check, in the order that names the
        cause first (an old firmware's angles before a joint out of range). Queries only:
        nothing moves, so ``doctor`` can call it after ``open`` (``powered`` False: servo
        power off is what an arm not yet powered on says, no fault). An arm that does not
        answer at all is one finding; one that stops answering partway raises ArmLost. A
        query this firmware does not have is said, and not polled later."""
        try:
            version = self._request(atom.SOFTWARE_VERSION)
        except ArmLost as exc:
            return [Finding("arm answers", False, str(exc))]
        found = [Finding("firmware", True, f"Atom firmware {version[0] / 10:g}")]
        power = self._request(atom.IS_POWER_ON)[:1] == b"\x01"
        fix = "switch it on and check its supply (avoidctl run powers it on over serial)"
        if power or powered:
            found.append(Finding("power", power, "servo power on" if power else "power off", fix))
        else:
            found.append(Finding("power", True, "servo power off (a run switches it on)"))
        found.append(self._judge_angles(self._request(atom.GET_ANGLES)))
        found.append(servos_finding(self._ask, self._request))
        temps = self._ask(atom.GET_SERVO_TEMPS)
        found.append(temperature_finding(temps, self.max_servo_temp_c))
        volts = self._ask(atom.GET_SERVO_VOLTAGES)
        found.append(Finding("voltage", True, span(volts, 0.1, "V")))
        error = self._ask(atom.GET_ERROR_INFO)
        found.append(error_finding(error))
        answers = zip(JUDGED, (error, temps), strict=True)
        self._polled = (atom.IS_POWER_ON, *(cmd for cmd, got in answers if got is not None))
        return found

    def poll_health(self) -> None:
        """Between frames, at most once a second: judge the polled replies that have come
        in (ArmFault on a servo fault or a temperature above the limit) and ask again.
        The queries are written once and never waited for; an overdue one makes check()
        raise ArmLost like any other."""
        arrived, self._arrived = self._arrived, {}
        for cmd, payload in arrived.items():
            finding = (
                error_finding(payload)
                if cmd == atom.GET_ERROR_INFO
                else temperature_finding(payload, self.max_servo_temp_c)
            )
            if not finding.ok:
                raise ArmFault(finding)
        now = time.monotonic()
        waiting = any(c in self._polled for c, _ in self._pending)
        if now >= self._next_poll and not waiting:
            for cmd in self._polled:
                self._mesg(cmd)
            self._next_poll = now + HEALTH_POLL_S
        if self.measure and all(c != atom.GET_ANGLES for c, _ in self._pending):
            self._mesg(atom.GET_ANGLES)

    def take_measured(self) -> Measured | None:
        """The newest angles that arrived since the last call, and when they were asked
        for (the Atom answers within milliseconds); None when none did."""
        measured, self._measured = self._measured, None
        return measured

    def _judge_angles(self, payload: bytes) -> Finding:
        finding, angles = angles_finding(payload)
        if angles is not None:
            self._angles = angles
        return finding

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
        payload = self._request(atom.GET_ANGLES)
        if len(payload) < 12:
            raise ArmLost(f"the arm on {self.port} gave no angles: {M5_SCREEN}")
        return atom.decode_angles(payload)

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
        self._unlock()

    def _unlock(self) -> None:
        if self._lock >= 0:
            with contextlib.suppress(OSError):
                os.close(self._lock)
            self._lock = -1
