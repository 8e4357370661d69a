"""What the step is given and what it carries: its parameters, resolved once from a
profile (``config.pipeline``), and the state one frame hands the next. Apart from the step
(``model``) and its per-reading stages (``readings``), which both take them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from avoidctl.step.expression import Carried, Expression
from avoidctl.step.windows import LongTerm


@dataclass(frozen=True, slots=True)
class Params:
    """What the step needs, resolved once from a profile, relationship and Dominance.

    ``avoidance_frames(intensity)``: how long the avoidance motion plays at it; ``scale``
    and ``offset_cm``: the sensor calibration applied to every raw reading before the clamp.
    ``approach_*``: k, v_ref and the cap on v in n's approach term; ``discharge``: what s
    is multiplied by on the frame an avoidance fires (1: kept, the ``refire`` reading);
    ``long_term``: the strain that lowers e_th (None: off); ``expression``: how an
    audience changes what is shown (None: the public face is the private state).
    """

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
    approach_gain: float = 0.0
    approach_ref_cm_s: float = 100.0
    approach_max_cm_s: float = 300.0
    discharge: float = 1.0
    long_term: LongTerm | None = None
    expression: Expression | None = None


@dataclass(frozen=True, slots=True)
class State:
    """Everything carried from one frame to the next. ``held_cm`` is also the distance of
    the last frame with a reading and ``missing_run`` the frames without one since: what
    the next reading's approach speed is measured from. ``avoid_until`` and
    ``avoid_intensity`` are the felt avoidance's, ``public`` the expressed actions'."""

    frame: int = 0
    s: float = 0.0
    held_cm: float | None = None
    missing_run: int = 0
    recent_raw: tuple[float, ...] = ()
    avoid_until: int = 0
    avoid_intensity: float = 0.0
    strain: float = 0.0
    public: Carried = Carried()  # noqa: RUF009 (frozen: one shared instance is safe)
