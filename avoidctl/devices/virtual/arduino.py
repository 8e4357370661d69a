"""A virtual Arduino with an HC-SR04: streams readings over a pty as the sketch does.

It speaks the shipped sketch's protocol: one reading per line in cm (``none`` for no
echo) every 60 ms, one reading at once for each poll byte ``p``, and ``s`` / ``r`` to
stop and resume streaming. With ``sensors`` N > 1 it speaks firmware/hcsr04_multi's: one
line per frame with a value per sensor, comma-separated (``23.4,none,87.0``); a scene
of plain distances is seen alike by every sensor, a scene of tuples (``side``) gives
each sensor its own. With ``noise`` it
misbehaves like a real sensor: jitter, dropped lines, no-echo lines, 0 cm readings and
~3300 cm spikes. Tests can also stall it, flood it, make it send garbage or spikes, and
unplug and replug it; ``fault`` (``sim arduino --fault``) makes it fail from the start as
a real one does: ``silent-after:S`` (nothing after S seconds: a crashed sketch, a loose
wire), ``garbage`` (a wrong baud) or ``count:N`` (N values a line: a sketch for another
number of sensors).
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from avoidctl.devices.virtual.pty import PtyDevice
from avoidctl.errors import InputError, Problem
from avoidctl.step.rate import FPS

PING_PERIOD_S = 0.06
PING_GAP_S = 0.03  # firmware/hcsr04_multi: one sensor after another, 30 ms apart
FAULTS = "silent-after:S|garbage|count:N"

Distances = tuple[float | None, ...]  # one frame: each sensor's distance (None: nothing)


class VirtualArduino(PtyDevice):
    name = "virtual-arduino"

    def __init__(
        self,
        scene: Sequence[float | Distances | None],
        *,
        sensors: int = 1,
        noise: bool = False,
        loop: bool = True,
        line_format: str = "{:.1f}",
        link: Path | None = None,
        seed: int = 7,
    ) -> None:
        self.sensors = sensors
        self.scene = [d if isinstance(d, tuple) else (d,) * sensors for d in scene or [None]]
        self.noise = noise
        self.loop = loop
        self.line_format = line_format
        self.random = random.Random(seed)
        self.ping_period_s = PING_PERIOD_S if sensors == 1 else PING_GAP_S * sensors
        self.period_s = self.ping_period_s
        self.stalled_until = 0.0
        self.garbage = False
        self.spikes = False
        self.streaming = True
        self.silent_after_s: float | None = None
        self.values: int | None = None  # values a line, when not one per sensor (a fault)
        self._start = self._born = time.monotonic()
        self._lock = threading.Lock()
        super().__init__(link)

    def rewind(self) -> None:
        """Start the scene again from its first frame (when the run's loop starts)."""
        self._start = time.monotonic()

    def hold(self, distance: float | None) -> None:
        """From now on the sensor sees an object held at ``distance`` cm (None: nothing)."""
        self.scene = [(distance,) * self.sensors]
        self.rewind()

    # faults, for tests
    def stall(self, seconds: float) -> None:
        self.stalled_until = time.monotonic() + seconds

    def flood(self, factor: float = 10.0) -> None:
        self.period_s = self.ping_period_s / factor

    def unplug(self) -> None:
        with self._lock:
            self.pty.unplug()

    def replug(self) -> None:
        with self._lock:
            self.pty.open()

    def distances_now(self) -> Distances:
        index = int((time.monotonic() - self._start) * FPS)
        if self.loop:
            index %= len(self.scene)
        return self.scene[min(index, len(self.scene) - 1)]

    def line(self) -> bytes | None:
        """The next line the sensor would print, or None for a dropped one."""
        if self.silent_after_s is not None and time.monotonic() - self._born > self.silent_after_s:
            return None
        if self.garbage:
            return (
                bytes(self.random.getrandbits(8) for _ in range(self.random.randint(1, 30))) + b"\n"
            )
        if self.spikes:
            return (
                ",".join(
                    f"{self.random.uniform(3200, 3500):.1f}" for _ in range(self.sensors)
                ).encode()
                + b"\n"
            )
        now = self.distances_now()
        texts = [self._value(distance) for distance in (now * 9)[: self.values or len(now)]]
        kept = [text for text in texts if text is not None]
        return (",".join(kept) + "\r\n").encode() if len(kept) == len(texts) else None

    def _value(self, distance: float | None) -> str | None:
        """One sensor's value as the sketch prints it, with noise if asked for; None: the
        line is lost (3 % of the values, so of the lines with one sensor)."""
        if self.noise:
            roll = self.random.random()
            if roll < 0.03:
                return None
            if roll < 0.04:
                distance = None
            elif roll < 0.05:
                distance = 0.0
            elif roll < 0.06:
                distance = self.random.uniform(3200, 3500)
            elif distance is not None:
                distance = max(0.0, distance + self.random.gauss(0, 0.4))
        return "none" if distance is None else self.line_format.format(distance)

    def _serve(self) -> None:
        next_ping = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                received = self.pty.read(max(0.0, min(next_ping - now, 0.01)))
                polled = b"p" in received
                if b"s" in received or b"r" in received:
                    self.streaming = received.rfind(b"r") > received.rfind(b"s")
                now = time.monotonic()
                due = now >= next_ping and self.streaming
                if (polled or due) and now >= self.stalled_until and self.pty.is_open:
                    line = self.line()
                    if line is not None:
                        self.pty.write(line)
            if due:
                next_ping += self.period_s
                if next_ping < now:
                    next_ping = now + self.period_s
            if not self.pty.is_open:
                time.sleep(0.01)


def apply_fault(device: VirtualArduino, spec: str) -> None:
    """Make ``device`` fail as ``--fault SPEC`` says (one of FAULTS), from now on; a spec
    it does not know is the user's input to fix (as the virtual myCobot's)."""
    name, _, value = spec.partition(":")
    try:
        if name == "silent-after" and float(value) >= 0:
            device.silent_after_s = float(value)
            return
        if name == "count" and 1 <= int(value) <= 9:
            device.values = int(value)
            return
    except ValueError:
        pass
    if spec == "garbage":
        device.garbage = True
        return
    raise InputError(Problem(f"{spec!r} is not a fault; one of {FAULTS}", field="--fault"))
