"""Several distance sensors, one reading a frame: each sensor's reading calibrated
(scale * raw + offset), then fused, the same in the live loop and in replay, so that a
log of several sensors replays to the very frames it recorded.

``nearest`` takes the closest reading of the frame: the robot minds the hand any of its
sensors sees, and a hand coming in from the side is felt as soon as one sensor has it.
``median`` takes the middle one (the mean of the middle two for an even count): one
sensor's spike or dropout does not move it, at the price of a hand that only one sensor
of three sees not counting. A missing reading (NaN) is left out; a frame without any
reading is missing (NaN) and the profile's ``missing_reading`` policy applies to it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

FusionMethod = Literal["nearest", "median"]


@dataclass(frozen=True, slots=True)
class Fusion:
    """How the readings of ``len(scales)`` sensors become one reading a frame."""

    method: FusionMethod
    scales: tuple[float, ...]
    offsets_cm: tuple[float, ...]

    @property
    def count(self) -> int:
        return len(self.scales)

    def fuse(self, raw_cm: np.ndarray) -> np.ndarray:
        """Frames x sensors raw readings (NaN: missing) -> each frame's reading (NaN when
        no sensor had one)."""
        calibrated = raw_cm * np.array(self.scales) + np.array(self.offsets_cm)
        fused = np.full(len(raw_cm), math.nan)
        seen = ~np.isnan(calibrated).all(axis=1)
        if seen.any():
            pick = np.nanmin if self.method == "nearest" else np.nanmedian
            fused[seen] = pick(calibrated[seen], axis=1)
        return fused

    def fuse_frame(self, raw_cm: Sequence[float | None]) -> float | None:
        """One frame's readings (None: missing) -> its reading, or None."""
        row = np.array([[math.nan if r is None else r for r in raw_cm]], dtype=float)
        value = float(self.fuse(row)[0])
        return None if math.isnan(value) else value
