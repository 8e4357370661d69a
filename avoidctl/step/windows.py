"""The felt avoidances: when s passes the tolerance, and how long each one plays; and the
long-term strain that lowers the tolerance of someone who keeps a hand near the limit.

The paper's Future Work: "long-term endurance parameters for cases where near-threshold
dislike is repeatedly induced without crossing the limit". Strain is a second, slow
accumulator of the seconds s spends above ``near`` * e_th, kept from frame to frame by
``retain`` (a half-life of minutes), and the effective tolerance is
e_th_eff = e_th * max(floor, 1 - gain * strain). It is fed by s against the base e_th,
not the lowered one, so it never feeds on itself; rest (s below the fraction) lets it
decay and restores the tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from avoidctl.step.phases import ENDURANCE, IDLE
from avoidctl.step.rate import FRAME_S
from avoidctl.step.recurrence import decayed_sum

Window = tuple[
    int, float, int
]  # where in the block it starts, its intensity, the frame it ends before


@dataclass(frozen=True, slots=True)
class LongTerm:
    """The strain accumulator's constants (profile ``long_term``)."""

    near: float  # strain grows while s > near * e_th
    gain: float  # k in e_th_eff = e_th * max(floor, 1 - k * strain), per second of strain
    retain: float  # strain kept from one frame to the next: 0.5 ** (FRAME_S / half_life_s)
    floor: float  # e_th_eff never falls below floor * e_th


@dataclass(frozen=True, slots=True)
class Fire:
    """An avoidance felt: where in the block, at what intensity (s/e_max, at most 1),
    the frame number it ends before, and s as it was when it fired (before a discharge)."""

    at: int
    level: float
    until: int
    s: float


def each_free(over: np.ndarray, first: int, until: int, fire: Callable[[int], int]) -> int:
    """Fire at each frame of ``over`` (indices into the block, rising) that is not inside
    the window before it: ``fire(i)`` starts one at i and says the frame it ends before.
    Only the fires are visited, not every frame above the threshold. The last end."""
    k = int(np.searchsorted(over, until - first))
    while k < len(over):
        until = fire(int(over[k]))
        k = int(np.searchsorted(over, until - first, side="left"))
    return until


@dataclass(frozen=True, slots=True)
class Tolerance:
    """e_th, and the strain that lowers it, for one block."""

    base: float
    long_term: LongTerm | None

    def strain(self, s: np.ndarray, initial: float) -> np.ndarray:
        """Strain after each frame of s, from ``initial`` before the first."""
        assert self.long_term is not None
        lt = self.long_term
        fed = np.where(s > lt.near * self.base, FRAME_S, 0.0)
        return decayed_sum(fed, lt.retain, initial)

    def effective(self, strain: np.ndarray) -> np.ndarray:
        """e_th_eff for each frame's strain (e_th itself without long_term)."""
        if self.long_term is None:
            return np.full(len(strain), self.base)
        lt = self.long_term
        lowered: np.ndarray = self.base * np.maximum(lt.floor, 1.0 - lt.gain * strain)
        return lowered


@dataclass(frozen=True, slots=True)
class Felt:
    """A block's private state after the model: s, the avoidances felt, the strain and
    the tolerance it left."""

    s: np.ndarray
    fires: list[Fire]
    strain: np.ndarray
    tolerance: np.ndarray


def felt_avoidances(
    n: np.ndarray,
    tolerance: Tolerance,
    decay: float,
    discharge: float,
    max_dislike: float,
    avoidance_frames: Callable[[float], int],
    first: int,
    start: tuple[float, float, int],
) -> Felt:
    """s = n + decay * s, and the avoidances: one fires when s exceeds e_th_eff and none
    is playing. ``first`` is the frame number of n[0]; ``start`` the s, strain and
    end-of-avoidance frame carried from before.

    With ``discharge`` 1 (refire) s does not depend on the avoidances: it and the strain
    are computed whole, and a fire is looked for only where s is above the tolerance;
    when one ends another fires if s is still above it. With a discharge, s is multiplied
    by it on each frame one fires, and s and strain after it are computed again from the
    discharged value, a stretch at a time (none can fire before the playing one ends)."""
    s0, strain0, until = start
    count = len(n)
    fires: list[Fire] = []

    def fire(i: int, s_i: float) -> Fire:
        level = min(s_i / max_dislike, 1.0)
        return Fire(i, level, first + i + avoidance_frames(level), s_i)

    if discharge == 1.0:
        s = decayed_sum(n, decay, s0)
        strain = tolerance.strain(s, strain0) if tolerance.long_term else np.zeros(count)
        tol = tolerance.effective(strain)

        def refire(i: int) -> int:
            fires.append(fire(i, float(s[i])))
            return fires[-1].until

        each_free(np.flatnonzero(s > tol), first, until, refire)
        return Felt(s, fires, strain, tol)
    s, strain, tol = np.empty(count), np.zeros(count), np.empty(count)
    at, s_carry, strain_carry, ahead = 0, s0, strain0, DISCHARGE_LOOKAHEAD
    while at < count:
        free = max(until - first, at)  # no fire before it
        end = min(count, free + ahead)
        s[at:end] = decayed_sum(n[at:end], decay, s_carry)
        if tolerance.long_term:
            strain[at:end] = tolerance.strain(s[at:end], strain_carry)
        tol[at:end] = tolerance.effective(strain[at:end])
        over = np.flatnonzero(s[free:end] > tol[free:end])
        if not len(over):
            at, s_carry, strain_carry, ahead = (
                end,
                float(s[end - 1]),
                float(strain[end - 1]),
                2 * ahead,
            )
            continue
        i = free + int(over[0])
        fires.append(fire(i, float(s[i])))
        until = fires[-1].until
        s[i] = s[i] * discharge
        at, s_carry, strain_carry, ahead = i + 1, float(s[i]), float(strain[i]), DISCHARGE_LOOKAHEAD
    return Felt(s, fires, strain, tol)


DISCHARGE_LOOKAHEAD = 64  # frames of s computed ahead at first, while none fires


def base_phases(
    s: np.ndarray, level: np.ndarray, idle_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Endurance (at ``level``) above the idle floor, else idle: the phases before any
    avoidance is painted over them."""
    enduring = s > idle_floor
    phase = np.where(enduring, ENDURANCE, IDLE).astype(np.int8)
    intensity: np.ndarray = np.where(enduring, level, 0.0)
    return phase, intensity


def paint(
    phase: np.ndarray,
    intensity: np.ndarray,
    fired: np.ndarray,
    code: int,
    first: int,
    carried: tuple[int, float],
    windows: Sequence[Window],
) -> tuple[int, float]:
    """Paint, in place, an action that plays for its whole window at the intensity it
    fired with: the one carried from before the block (``carried``: the frame it ends
    before, its intensity), then each of ``windows``; returns the last one's end and
    intensity, to carry on."""
    until, level = carried
    if until > first:
        end = min(until - first, len(phase))
        phase[:end], intensity[:end] = code, level
    for at, level, until in windows:
        end = min(until - first, len(phase))
        phase[at:end], intensity[at:end] = code, level
        fired[at] = True
    return until, level
