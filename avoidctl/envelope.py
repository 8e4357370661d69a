"""The safety envelope: the one function every joint target passes before the arm.

Joint limits, the speed caps (a lower one for motions that head toward the person, as
the paper's Ethics section asks that a strike be non-painful) and ``max_step_deg``, the
largest change of any joint between two consecutive 10 fps targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from avoidctl.profile import Joints, Safety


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

    @classmethod
    def from_safety(cls, safety: Safety) -> Envelope:
        return cls(
            limits=tuple(safety.joint_limits_deg),
            max_speed=safety.max_speed_pct,
            approach_max_speed=min(safety.strike_max_speed_pct, safety.max_speed_pct),
            max_step=safety.max_step_deg,
        )

    def speed_cap(self, approaches_person: bool) -> int:
        return self.approach_max_speed if approaches_person else self.max_speed

    def enforce(
        self, wanted: tuple[float, ...], previous: Joints, speed: float, approaches_person: bool
    ) -> Command:
        """The target moved at most ``max_step`` from ``previous`` per joint, then clipped to
        the limits (``previous`` is inside them, so the step bound still holds), and the
        speed made an int within 1..cap."""
        cap = self.speed_cap(approaches_person)
        sent_speed = min(max(round(speed), 1), cap) if math.isfinite(speed) else 1
        if wanted == previous:  # holding still: previous is already inside the envelope
            return Command(previous, sent_speed)
        step = self.max_step
        out = []
        for want, prev, (lo, hi) in zip(wanted, previous, self.limits, strict=True):
            x = want if math.isfinite(want) else prev  # never happens by design; hold if it does
            if x > prev + step:
                x = prev + step
            elif x < prev - step:
                x = prev - step
            if x < lo:
                x = lo
            elif x > hi:
                x = hi
            out.append(x)
        return Command((out[0], out[1], out[2], out[3], out[4], out[5]), sent_speed)
