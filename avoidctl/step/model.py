"""The paper's internal state, one 10 fps frame at a time (the Step).

    calibration -> median -> clamp -> v_t -> n_t = a*exp(b*d_t)*(1 + k*v_t/v_ref)
        -> s_t = n_t + c*s_{t-1} -> felt phase (and, after an avoidance, s_t * discharge)
        -> expressed phase, given the audience (avoidctl.step.expression)

With the defaults, k = 0 (no ``approach_gain``), a discharge of 1 (``after_avoidance:
refire``), no ``long_term`` strain and no ``expression`` (or nobody watching), every
frame is the paper's model's, and the expressed phase is the felt one.

``advance`` is pure: the parameters, the previous state and the readings (None for a
missing one) and audience give the next state and the frames' records. No clock, no
I/O, no randomness, so the live run (one frame at a time) and a replay of its log (a
block at a time) compute the very same frames.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from avoidctl.step.expression import Carried, express
from avoidctl.step.params import Params as Params
from avoidctl.step.params import State as State
from avoidctl.step.phases import AVOID_EVENT as AVOID_EVENT
from avoidctl.step.phases import AVOIDANCE as AVOIDANCE
from avoidctl.step.phases import ENDURANCE as ENDURANCE
from avoidctl.step.phases import IDLE as IDLE
from avoidctl.step.phases import MASKED as MASKED
from avoidctl.step.phases import MASKED_EVENT, event_of
from avoidctl.step.phases import PHASES as PHASES
from avoidctl.step.phases import Phase as Phase
from avoidctl.step.readings import approach_speeds, dislike, medians, with_missing
from avoidctl.step.readings import clamp as clamp
from avoidctl.step.readings import momentary_dislike as momentary_dislike
from avoidctl.step.windows import Tolerance, base_phases, felt_avoidances, paint


@dataclass(frozen=True, slots=True)
class Frame:
    """One frame's record: what the robot sensed, felt and expressed. ``phase``,
    ``motion``, ``intensity`` and ``event`` are what it showed; ``felt_*`` what it felt."""

    frame: int
    distance_raw_cm: float | None
    distance_cm: float
    n: float
    s: float
    phase: Phase
    motion: str
    intensity: float
    event: str
    approach_cm_s: float = 0.0
    audience: int = 0
    felt_phase: Phase | None = None  # None: as ``phase``
    felt_intensity: float | None = None  # None: as ``intensity``
    strain: float = 0.0
    tolerance_eff: float | None = None  # None: not known (previews)


@dataclass(frozen=True, slots=True)
class Frames:
    """Consecutive frames column by column: what ``advance`` computes for a block of
    readings. Frame ``i`` of the block is frame number ``first + i``. ``phase``,
    ``intensity`` and ``fired`` are what the robot showed; ``felt_*`` what it felt (the
    same arrays when nothing masks it)."""

    first: int
    distance_raw_cm: np.ndarray  # NaN where the reading is missing
    distance_cm: np.ndarray
    n: np.ndarray
    s: np.ndarray
    phase: np.ndarray  # PHASES codes
    intensity: np.ndarray
    fired: np.ndarray  # bool: a shown action (an avoidance, a masked one) fires here
    endurance_motion: str
    avoidance_motion: str
    approach_cm_s: np.ndarray  # v_t, the approach speed n was computed with
    audience: np.ndarray  # people watching (ints)
    felt_phase: np.ndarray
    felt_intensity: np.ndarray
    felt_fired: np.ndarray  # bool: an avoidance is felt to fire here
    strain: np.ndarray
    tolerance_eff: np.ndarray  # e_th_eff: e_th lowered by the strain (NaN: not known)
    masked_motion: str = ""

    @classmethod
    def of(cls, frames: Sequence[Frame]) -> Frames:
        """Frames made one by one (previews and tests) as a block."""
        motions = {f.phase: f.motion for f in frames}
        phase = np.array([PHASES.index(f.phase) for f in frames], dtype=np.int8)
        intensity = np.array([f.intensity for f in frames])
        fired = np.array([f.event in (AVOID_EVENT, MASKED_EVENT) for f in frames], dtype=bool)
        felt = [f.felt_phase or f.phase for f in frames]
        return cls(
            frames[0].frame if frames else 1,
            np.array([f.distance_raw_cm for f in frames], dtype=float),
            np.array([f.distance_cm for f in frames]),
            np.array([f.n for f in frames]),
            np.array([f.s for f in frames]),
            phase,
            intensity,
            fired,
            motions.get(Phase.endurance, ""),
            motions.get(Phase.avoidance, ""),
            np.array([f.approach_cm_s for f in frames]),
            np.array([f.audience for f in frames], dtype=np.int64),
            np.array([PHASES.index(p) for p in felt], dtype=np.int8),
            np.array(
                [f.intensity if f.felt_intensity is None else f.felt_intensity for f in frames]
            ),
            fired & (phase == AVOIDANCE),
            np.array([f.strain for f in frames]),
            np.array([math.nan if f.tolerance_eff is None else f.tolerance_eff for f in frames]),
            motions.get(Phase.masked, ""),
        )

    def __len__(self) -> int:
        return len(self.distance_raw_cm)

    def motion(self, code: int) -> str:
        return (
            (self.endurance_motion, self.avoidance_motion, self.masked_motion)[code - 1]
            if code
            else ""
        )

    def frame(self, i: int) -> Frame:
        code = int(self.phase[i])
        raw = float(self.distance_raw_cm[i])
        tolerance = float(self.tolerance_eff[i])
        return Frame(
            self.first + i,
            None if math.isnan(raw) else raw,
            float(self.distance_cm[i]),
            float(self.n[i]),
            float(self.s[i]),
            PHASES[code],
            self.motion(code),
            float(self.intensity[i]),
            event_of(bool(self.fired[i]), code),
            float(self.approach_cm_s[i]),
            int(self.audience[i]),
            PHASES[int(self.felt_phase[i])],
            float(self.felt_intensity[i]),
            float(self.strain[i]),
            None if math.isnan(tolerance) else tolerance,
        )


Audience = Sequence[int] | np.ndarray | None  # people watching, per frame; None: nobody
Readings = Sequence[float | None] | np.ndarray  # cm per frame; None or NaN: missing


def advance(
    p: Params,
    state: State,
    readings: Readings,
    audience: Audience = None,
) -> tuple[State, Frames]:
    """Advance one frame per reading (and per audience count: none is nobody watching):
    the one implementation of the step, for a live frame (a block of one) and a whole
    log alike, so both compute the very same numbers.

    Each stage is elementwise where the paper's equations are (calibration, clamp, v, n)
    and a loop only where a frame depends on the one before (s, strain, the avoidance
    windows); n comes from ``math.exp`` for every distinct distance (times the approach
    factor, an elementwise product), so no vector library's rounding differs between a
    block of one and a block of a million."""
    count = len(readings)
    raw = np.asarray(readings, dtype=float)  # None -> NaN; readings themselves are finite
    present = ~np.isnan(raw)
    with np.errstate(over="ignore"):  # a huge reading calibrated is inf: beyond the clamp
        measured = p.scale * raw[present] + p.offset_cm
    recent = state.recent_raw
    if p.median_window > 1:
        measured, recent = medians(measured, recent, p.median_window)
    distance, held, missing_run = with_missing(p, state, present, clamp(measured, p))
    speed = approach_speeds(p, state, present, distance)
    n = dislike(p, distance, speed)
    first = state.frame + 1  # frame number of n[0]
    felt = felt_avoidances(
        n,
        Tolerance(p.tolerance, p.long_term),
        p.decay,
        p.discharge,
        p.max_dislike,
        p.avoidance_frames,
        first,
        (state.s, state.strain, state.avoid_until),
    )
    s = felt.s
    endurance = base_phases(s, s / felt.tolerance, p.idle_floor)
    phase, intensity = endurance[0].copy(), endurance[1].copy()
    fired = np.zeros(count, dtype=bool)
    windows = [(f.at, f.level, f.until) for f in felt.fires]
    carried = (state.avoid_until, state.avoid_intensity)
    avoid_until, avoid_intensity = paint(
        phase, intensity, fired, AVOIDANCE, first, carried, windows
    )
    watching = np.zeros(count, dtype=np.int64) if audience is None else np.asarray(audience)
    shown_phase, shown_intensity, shown_fired = phase, intensity, fired
    if count and phase[-1] != AVOIDANCE:
        avoid_until, avoid_intensity = 0, 0.0
    public = Carried((avoid_until, avoid_intensity))  # what is shown is what is felt
    as_felt = Carried((state.avoid_until, state.avoid_intensity))
    if p.expression is not None and (watching.any() or state.public != as_felt):
        shown = express(
            p.expression,
            felt,
            endurance,
            watching,
            p.max_dislike,
            p.avoidance_frames,
            first,
            state.public,
        )
        shown_phase, shown_intensity, shown_fired = shown.phase, shown.intensity, shown.fired
        public = _settled(shown.carried, int(shown_phase[-1])) if count else state.public
    next_state = State(
        state.frame + count,
        float(s[-1]) if count else state.s,
        held,
        missing_run,
        recent,
        avoid_until,
        avoid_intensity,
        float(felt.strain[-1]) if count else state.strain,
        public,
    )
    frames = Frames(
        first,
        raw,
        distance,
        n,
        s,
        shown_phase,
        shown_intensity,
        shown_fired,
        p.endurance_motion,
        p.avoidance_motion,
        speed,
        watching,
        phase,
        intensity,
        fired,
        felt.strain,
        felt.tolerance,
        "" if p.expression is None else p.expression.masked_motion,
    )
    return next_state, frames


def _settled(public: Carried, last: int) -> Carried:
    """The public actions carried on: none that has ended (so that a state after an
    action is the state of a block that never had it, as the felt one's is)."""
    return Carried(
        public.avoidance if last == AVOIDANCE else (0, 0.0),
        public.masked if last == MASKED else (0, 0.0),
    )
