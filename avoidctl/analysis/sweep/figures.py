"""What a sweep keeps of each combination over a log (``Figures``), what its step reads
of a block (``Lookup``), and the model's own formulas for arrays of combinations: how long
an avoidance plays, and how far into its frame s crossed the threshold."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from avoidctl.step.rate import FPS


def crossing_fraction(before: Any, at: Any, threshold: Any) -> Any:
    """How far into the frame where s passes ``threshold`` it does so, in [0, 1): s rises
    from ``before`` (s of the frame before, at most the threshold) to ``at`` (above it),
    taken as a straight line; for floats or arrays alike."""
    return (threshold - before) / (at - before)


def avoidance_frames(
    speed_min: np.ndarray,
    speed_max: np.ndarray,
    speed_gain: np.ndarray,
    speed_cap: np.ndarray,
    total_s: np.ndarray,
    intensity: np.ndarray,
) -> np.ndarray:
    """animate.Avoidance.frames for arrays: the same operations in the same order
    (round half to even, like Python's round)."""
    raw = (speed_min + (speed_max - speed_min) * np.minimum(intensity, 1.0)) * speed_gain
    speed = np.maximum(1.0, np.minimum(np.rint(raw), speed_cap))
    seconds = total_s / (speed / speed_max)
    frames: np.ndarray = np.maximum(1.0, np.ceil(seconds * FPS - 1e-9))
    return frames


@dataclass
class Figures:
    """What each combination has done so far over one log."""

    count: int
    crossing: bool = False  # also each one's crossing_fraction at its first avoidance
    s: np.ndarray = field(init=False)
    until: np.ndarray = field(init=False)
    first: np.ndarray = field(init=False)
    avoid_count: np.ndarray = field(init=False)
    intensity_sum: np.ndarray = field(init=False)
    endurance: np.ndarray = field(init=False)
    fraction: np.ndarray | None = field(init=False)

    BYTES_PER_COMBINATION = 8 * 7  # its arrays, with the crossing fraction

    def __post_init__(self) -> None:
        self.s = np.zeros(self.count)
        self.until = np.zeros(self.count)
        self.first = np.zeros(self.count, dtype=np.int64)
        self.avoid_count = np.zeros(self.count, dtype=np.int64)
        self.intensity_sum = np.zeros(self.count)
        self.endurance = np.zeros(self.count, dtype=np.int64)
        self.fraction = np.zeros(self.count) if self.crossing else None

    def fill(self, part: slice | np.ndarray, figures: Figures) -> None:
        """Set the combinations ``part`` to a piece's ``figures``."""
        self.s[part], self.until[part], self.first[part] = figures.s, figures.until, figures.first
        self.avoid_count[part] = figures.avoid_count
        self.intensity_sum[part], self.endurance[part] = figures.intensity_sum, figures.endurance
        if self.fraction is not None and figures.fraction is not None:
            self.fraction[part] = figures.fraction

    def stats(self, frames: int) -> Iterator[dict[str, Any]]:
        """Each combination's replay figures (Summary.stats, without times), in order:
        the arrays read as Python numbers once, not an element at a time."""
        for first, count, total, enduring in zip(
            self.first.tolist(),
            self.avoid_count.tolist(),
            self.intensity_sum.tolist(),
            self.endurance.tolist(),
            strict=True,
        ):
            yield {
                "first_avoid_frame": first or None,
                "avoid_count": count,
                "mean_intensity": total / count if count else None,
                "endurance_share": enduring / max(frames, 1),
            }


@dataclass(frozen=True)
class Lookup:
    """n of a block's frames for a chunk: ``rows`` (each frame's distinct distance) into
    ``table`` (n per distinct distance and curve; ``n_of`` its one column when the chunk
    has one curve), ``local`` each combination's curve; ``speeds`` the frames' v."""

    rows: np.ndarray
    table: np.ndarray
    n_of: np.ndarray | None
    local: np.ndarray
    speeds: np.ndarray
