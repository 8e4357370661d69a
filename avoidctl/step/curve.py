"""Keyframed joint curves sampled at any time, and the easing they use.

A curve is six joint offsets from the neutral pose at increasing times, interpolated
linearly or with a minimum-jerk profile; the motion files' keyframes become one of these
when a pipeline is built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from avoidctl.step.rate import FPS

Joints = tuple[float, float, float, float, float, float]
ZERO: Joints = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
FloatOrArray = TypeVar("FloatOrArray", float, np.ndarray)


def min_jerk(u: FloatOrArray) -> FloatOrArray:
    """The minimum-jerk easing 10u^3 - 15u^4 + 6u^5, for a number or elementwise."""
    eased: FloatOrArray = u * u * u * (10 + u * (-15 + 6 * u))
    return eased


def _linear(u: FloatOrArray) -> FloatOrArray:
    return u


class Curve:
    """Offsets from the neutral pose at keyframe ``times``, sampled at any time."""

    def __init__(
        self, times: Sequence[float], points: Sequence[tuple[float, ...]], smooth: bool
    ) -> None:
        self.times = list(times)
        self.points = list(points)
        self.end_s = self.times[-1]
        self._times = np.array(self.times)
        self._points = np.array(self.points, dtype=float)
        self._ease = min_jerk if smooth else _linear

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The offsets at each of the times ``t``, one row each, held at the ends."""
        times, points = self._times, self._points
        k = np.clip(np.searchsorted(times, t, side="left"), 1, len(times) - 1)
        u = self._ease((t - times[k - 1]) / (times[k] - times[k - 1]))
        a, b = points[k - 1], points[k]
        out: np.ndarray = a + (b - a) * u[:, None]
        out[t <= 0] = points[0]
        out[t >= self.end_s] = points[-1]
        return out

    def sample_looped(self, t: np.ndarray) -> np.ndarray:
        return self.sample(np.fmod(t, self.end_s))

    def at(self, t: float) -> tuple[float, ...]:
        """The offset at one time."""
        return tuple(self.sample(np.array([t]))[0].tolist())


def frames_for(seconds: float) -> int:
    """How many 10 fps frames it takes to cover ``seconds`` (at least one)."""
    return max(1, math.ceil(seconds * FPS - 1e-9))
