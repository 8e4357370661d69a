"""The paper's internal state, one 10 fps frame at a time (the Step).

    calibration -> median -> clamp -> n_t = a*exp(b*d_t) -> s_t = n_t + c*s_{t-1} -> phase

``step`` is pure: the parameters, the previous state and one reading (or None for a
missing one) give the next state and the frame's record. No clock, no I/O, no
randomness, so the live run and a replay of its log compute the very same frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from statistics import median

from avoidctl.names import Dominance, RelationshipName
from avoidctl.profile import Profile
from avoidctl.rate import FPS


class Phase(StrEnum):
    idle = "idle"
    endurance = "endurance"
    avoidance = "avoidance"


AVOID_EVENT = "avoid"


@dataclass(frozen=True, slots=True)
class Params:
    """What the step needs, resolved once from a profile, relationship and Dominance."""

    a: float
    b: float
    decay: float
    personal_space_cm: float
    tolerance: float
    max_dislike: float
    idle_floor: float
    min_cm: float
    below_min_cm: float
    max_cm: float
    above_max_cm: float
    hold_frames: int
    missing_cm: float
    median_window: int
    avoidance_frames: Callable[[float], int]
    endurance_motion: str
    avoidance_motion: str
    scale: float = 1.0
    offset_cm: float = 0.0

    @classmethod
    def from_profile(
        cls,
        profile: Profile,
        relationship: RelationshipName,
        dominance: Dominance,
        avoidance_frames: Callable[[float], int],
        calibration: tuple[float, float] = (1.0, 0.0),
    ) -> Params:
        """``avoidance_frames(intensity)``: how long the avoidance motion plays at it;
        ``calibration``: (scale, offset_cm) applied to every raw reading before the clamp."""
        rel = profile.relationships.get(relationship)
        a, b = rel.curve()
        motions = profile.motions.get(dominance)
        return cls(
            a=a,
            b=b,
            decay=profile.decay if rel.decay is None else rel.decay,
            personal_space_cm=rel.personal_space_cm,
            tolerance=rel.tolerance,
            max_dislike=rel.max_dislike,
            idle_floor=profile.idle_floor * rel.tolerance,
            min_cm=profile.clamp.min_cm,
            below_min_cm=profile.clamp.below_min_cm,
            max_cm=profile.clamp.max_cm,
            above_max_cm=profile.clamp.above_max_cm,
            hold_frames=round(profile.missing_reading.hold_s * FPS),
            missing_cm=profile.missing_reading.then_cm,
            median_window=profile.median_window,
            avoidance_frames=avoidance_frames,
            endurance_motion=motions.endurance,
            avoidance_motion=motions.avoidance,
            scale=calibration[0],
            offset_cm=calibration[1],
        )


@dataclass(frozen=True, slots=True)
class State:
    """Everything carried from one frame to the next."""

    frame: int = 0
    s: float = 0.0
    held_cm: float | None = None
    missing_run: int = 0
    recent_raw: tuple[float, ...] = ()
    avoid_until: int = 0
    avoid_intensity: float = 0.0


@dataclass(frozen=True, slots=True)
class Frame:
    """One frame's record: what the robot sensed, felt and expressed."""

    frame: int
    distance_raw_cm: float | None
    distance_cm: float
    n: float
    s: float
    phase: Phase
    motion: str
    intensity: float
    event: str


def clamp(raw_cm: float, p: Params) -> float:
    """The paper's clamp: below the sensor's near limit is touching, above its far limit nobody."""
    if raw_cm < p.min_cm:
        return p.below_min_cm
    if raw_cm > p.max_cm:
        return p.above_max_cm
    return raw_cm


def momentary_dislike(distance_cm: float, p: Params) -> float:
    """n_t = a*exp(b*d_t) inside the personal space, 0 outside it."""
    if distance_cm >= p.personal_space_cm:
        return 0.0
    return p.a * math.exp(p.b * distance_cm)


def step(p: Params, state: State, raw_cm: float | None) -> tuple[State, Frame]:
    """Advance one frame. ``raw_cm`` is the sensor's reading, or None when it is missing."""
    frame = state.frame + 1
    recent = state.recent_raw
    if raw_cm is not None:
        measured = p.scale * raw_cm + p.offset_cm
        if p.median_window > 1:
            recent = (*recent, measured)[-p.median_window :]
            distance = clamp(median(recent), p)
        else:
            distance = clamp(measured, p)
        held: float | None = distance
        missing_run = 0
    else:
        missing_run = state.missing_run + 1
        held = state.held_cm
        distance = held if held is not None and missing_run <= p.hold_frames else p.missing_cm
    n = momentary_dislike(distance, p)
    s = n + p.decay * state.s
    phase, intensity, event, avoid_until, avoid_intensity = _phase(p, state, frame, s)
    motion = (
        p.avoidance_motion
        if phase is Phase.avoidance
        else p.endurance_motion
        if phase is Phase.endurance
        else ""
    )
    next_state = State(frame, s, held, missing_run, recent, avoid_until, avoid_intensity)
    return next_state, Frame(frame, raw_cm, distance, n, s, phase, motion, intensity, event)


def _phase(p: Params, state: State, frame: int, s: float) -> tuple[Phase, float, str, int, float]:
    """Every phase transition in one place.

    An avoidance fires when s exceeds e_th and none is playing; it plays for its whole
    length at the intensity it fired with. When it ends it fires again if s is still above
    e_th; otherwise the robot is back in endurance (or idle) and the next crossing fires.
    """
    if frame < state.avoid_until:
        return Phase.avoidance, state.avoid_intensity, "", state.avoid_until, state.avoid_intensity
    if s > p.tolerance:
        intensity = min(s / p.max_dislike, 1.0)
        until = frame + p.avoidance_frames(intensity)
        return Phase.avoidance, intensity, AVOID_EVENT, until, intensity
    if s > p.idle_floor:
        return Phase.endurance, s / p.tolerance, "", 0, 0.0
    return Phase.idle, 0.0, "", 0, 0.0
