"""Honne and tatemae: what the robot shows, given what it feels and who is watching.

The paper's Future Work: "avoidance behaviors should be designed with honne-tatemae
dynamics in mind - the robot's public face versus its private state - grounded in
relationship and social context", because revealing real feelings too bluntly
distresses users "when the relationship does not yet feel close to the user or when
others are present and watching".

The private state (s, the felt avoidances) is the model's and never depends on the
audience. The public face does, through the audience's weight w in [0, 1]: with A
people watching, w = min(1, (A / audience_full) ** audience_exponent), the power law of
social impact theory (Latane 1981: the impact of others present grows as N^t, t < 1).
Then, for the relationship at hand:

- the endurance shows ``1 - (1 - shown) * w`` of the felt intensity (the amplitude mask);
- an avoidance shows only when s passes ``e_th_eff * (1 + threshold_raise * w)``, the
  raised public threshold (later, or never);
- an avoidance felt but not shown plays the ``masked`` motion instead, a small polite
  one-shot, for its own length, unless a public avoidance takes over.

With w = 0 (nobody watching) every one of these is the felt one, exactly: the public
threshold is e_th_eff itself and the mask multiplies by 1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from avoidctl.step.phases import AVOIDANCE, MASKED
from avoidctl.step.windows import Felt, Window, each_free, paint


@dataclass(frozen=True, slots=True)
class Expression:
    """How an audience changes the public face, for one relationship."""

    shown: float  # share of the felt endurance shown before a full audience
    threshold_raise: float  # the public threshold is e_th_eff * (1 + threshold_raise * w)
    audience_full: int  # watchers at which w reaches 1
    audience_exponent: float  # w = min(1, (A / audience_full) ** audience_exponent)
    masked_motion: str
    masked_frames: Callable[[float], int]  # how long the masked motion plays at an intensity


@dataclass(frozen=True, slots=True)
class Carried:
    """The public actions playing at a block's start: each one's end frame and intensity."""

    avoidance: tuple[int, float] = (0, 0.0)
    masked: tuple[int, float] = (0, 0.0)


def audience_weight(ex: Expression, audience: np.ndarray) -> np.ndarray:
    """w for each frame's audience: 0 with nobody watching, 1 from ``audience_full`` on."""
    ratio = np.minimum(audience / ex.audience_full, 1.0)
    weight: np.ndarray = ratio**ex.audience_exponent
    return weight


def public_threshold(ex: Expression, tolerance: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """What s must pass for an avoidance to show: e_th_eff raised by the audience's
    weight (``audience_weight``), e_th_eff (1 + threshold_raise w)."""
    raised: np.ndarray = tolerance * (1.0 + ex.threshold_raise * weight)
    return raised


@dataclass(frozen=True, slots=True)
class Public:
    phase: np.ndarray
    intensity: np.ndarray
    fired: np.ndarray
    carried: Carried


def express(
    ex: Expression,
    felt: Felt,
    felt_endurance: tuple[np.ndarray, np.ndarray],
    audience: np.ndarray,
    max_dislike: float,
    avoidance_frames: Callable[[float], int],
    first: int,
    carried: Carried,
) -> Public:
    """The public phase, intensity and fires of a block whose private state is ``felt``;
    ``felt_endurance`` is the felt phase and intensity before any avoidance is painted."""
    weight = audience_weight(ex, audience)
    count = len(weight)
    s = felt.s.copy()  # s as each avoidance felt it, before any discharge
    for f in felt.fires:
        s[f.at] = f.s
    threshold = public_threshold(ex, felt.tolerance, weight)
    public: list[Window] = []

    def show(i: int) -> int:
        level = min(float(s[i]) / max_dislike, 1.0)
        public.append((i, level, first + i + avoidance_frames(level)))
        return public[-1][2]

    each_free(np.flatnonzero(s > threshold), first, carried.avoidance[0], show)
    phase = felt_endurance[0].copy()
    intensity = felt_endurance[1] * (1.0 - (1.0 - ex.shown) * weight)
    fired = np.zeros(count, dtype=bool)
    showing = np.zeros(count, dtype=np.int8)
    paint(
        showing, np.zeros(count), np.zeros(count, dtype=bool), 1, first, carried.avoidance, public
    )
    starts = [at for at, _, _ in public]
    masked: list[Window] = []
    held_until = _cut(carried.masked[0], -1, starts, first)
    for f in felt.fires:
        if showing[f.at] or first + f.at < held_until:
            continue
        held_until = _cut(first + f.at + ex.masked_frames(f.level), f.at, starts, first)
        masked.append((f.at, f.level, held_until))
    masked_carry = (_cut(carried.masked[0], -1, starts, first), carried.masked[1])
    last_masked = paint(phase, intensity, fired, MASKED, first, masked_carry, masked)
    last_public = paint(phase, intensity, fired, AVOIDANCE, first, carried.avoidance, public)
    return Public(phase, intensity, fired, Carried(last_public, last_masked))


def _cut(until: int, at: int, starts: Sequence[int], first: int) -> int:
    """A masked action's end, brought forward to the first public avoidance after it starts."""
    later = [start for start in starts if start > at]
    return min(until, first + later[0]) if later else until
