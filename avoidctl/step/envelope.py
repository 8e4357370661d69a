"""The safety envelope: the one function every joint target passes before the arm.

Joint limits, the speed caps (a lower one for motions that head toward the person, as
the paper's Ethics section asks that a strike be non-painful) and ``max_step_deg``, the
largest change of any joint between two consecutive 10 fps targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from avoidctl.step.curve import Joints


@dataclass(frozen=True, slots=True)
class Command:
    """What is actually sent to the arm for one frame."""

    target: Joints
    speed: int


@dataclass(frozen=True, slots=True)
class Envelope:
    limits: tuple[tuple[float, float], ...]
    max_speed: int
    approach_max_speed: int
    max_step: float

    def outside(self, pose: Joints) -> list[str]:
        """The joints of ``pose`` outside the limits, as "J1 120 deg (limits -50..50)"."""
        return [
            f"J{j + 1} {x:g} deg (limits {lo:g}..{hi:g})"
            for j, (x, (lo, hi)) in enumerate(zip(pose, self.limits, strict=True))
            if not lo <= x <= hi
        ]

    def speed_cap(self, approaches_person: bool) -> int:
        return self.approach_max_speed if approaches_person else self.max_speed

    def enforce(
        self, wanted: tuple[float, ...], previous: Joints, speed: float, approaches_person: bool
    ) -> Command:
        """One target through the envelope (see ``enforce_all``)."""
        commands = self.enforce_all(
            np.array([wanted], dtype=float),
            previous,
            np.array([speed], dtype=float),
            np.array([approaches_person]),
        )
        return commands.command(0)

    def enforce_all(
        self,
        wanted: np.ndarray,
        previous: Joints,
        speeds: np.ndarray,
        approaches_person: np.ndarray,
    ) -> Commands:
        """Consecutive targets, one row per frame: each clipped to the limits, then moved at
        most ``max_step`` per joint from the one sent before it (``previous`` before the
        first), so no step is ever larger, not even the first from an arm found outside
        the limits: such an arm is brought inside ``max_step`` a frame. The speeds are made
        ints within 1..cap.

        Where a row already lies within a step of the row before it and inside the limits,
        it is sent as it is; only from a row that is not does it go frame by frame, until
        the sent targets are back on the wanted ones.
        """
        caps = np.where(approaches_person, self.approach_max_speed, self.max_speed)
        finite = np.isfinite(speeds)
        sent_speeds = np.where(
            finite, np.minimum(np.maximum(np.rint(np.where(finite, speeds, 1)), 1), caps), 1
        ).astype(np.int64)
        lo, hi = self._bounds
        step = self.max_step
        before = np.vstack([np.array(previous, dtype=float), wanted[:-1]])
        fits = (
            (wanted <= before + step) & (wanted >= before - step) & (wanted >= lo) & (wanted <= hi)
        ).all(axis=1)
        sent = wanted.copy()
        resume = 0
        for i in np.flatnonzero(~fits).tolist():
            if i < resume:
                continue
            last = tuple(sent[i - 1].tolist()) if i else previous
            while i < len(sent):
                row = self._bounded(wanted[i].tolist(), last)
                sent[i] = row
                if row == tuple(wanted[i].tolist()):
                    break  # back on the wanted targets: the check above holds again
                last, i = row, i + 1
            resume = i + 1
        return Commands(sent, sent_speeds)

    @property
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([lo for lo, _ in self.limits]), np.array([hi for _, hi in self.limits])

    def _bounded(self, wanted: list[float], previous: Joints) -> Joints:
        step = self.max_step
        out = []
        for want, prev, (lo, hi) in zip(wanted, previous, self.limits, strict=True):
            x = want if math.isfinite(want) else prev  # never happens by design; hold if it does
            if x < lo:
                x = lo
            elif x > hi:
                x = hi
            if x > prev + step:
                x = prev + step
            elif x < prev - step:
                x = prev - step
            out.append(x)
        return (out[0], out[1], out[2], out[3], out[4], out[5])


@dataclass(frozen=True, slots=True)
class Commands:
    """Consecutive frames' commands: targets one row per frame, and their speeds."""

    targets: np.ndarray
    speeds: np.ndarray

    @classmethod
    def of(cls, commands: list[Command]) -> Commands:
        return cls(
            np.array([c.target for c in commands], dtype=float).reshape(-1, 6),
            np.array([c.speed for c in commands], dtype=np.int64),
        )

    def __len__(self) -> int:
        return len(self.speeds)

    def command(self, i: int) -> Command:
        t = self.targets[i].tolist()
        return Command((t[0], t[1], t[2], t[3], t[4], t[5]), int(self.speeds[i]))
