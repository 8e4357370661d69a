"""The Sharp IR distance sensor's curve (firmware/hcsr04_ir): its output voltage falls
with distance as a power law, distance = k * volts^p (p near -1.1 for the GP2Y0A21 and
GP2Y0A02), which a straight line in log-log space fits by least squares.

Its readings spike and step, so each true distance counts once, by the median of its
voltages; a voltage at or below IR_FLOOR_V is nothing in range, not a reading. The fit
is printed as the sketch's IR_K and IR_P: the curve lives in the sketch, which prints
distances, as every sketch of avoidctl does.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from avoidctl.errors import InputError, Problem

IR_FLOOR_V = 0.1  # below: the output of a Sharp that sees nothing, or not wired
MAX_V = 5.5  # the UNO's analog input reads 0-5 V: more is no voltage it printed
# What a Sharp of this class gives: p outside this is another sensor, or pairs mixed up
P_RANGE = (-2.0, -0.5)


@dataclass(frozen=True)
class IrCurve:
    """distance = k * volts^p, fitted through ``points`` (true cm, median volts)."""

    k: float
    p: float
    points: tuple[tuple[float, float], ...]

    def distance_cm(self, volts: float) -> float:
        return self.k * math.pow(volts, self.p)

    @property
    def rms_residual_cm(self) -> float:
        errors = [self.distance_cm(v) - d for d, v in self.points]
        return math.sqrt(statistics.fmean(e * e for e in errors))

    def sketch_lines(self) -> list[str]:
        """The constants to put in firmware/hcsr04_ir/hcsr04_ir.ino."""
        return [f"const float IR_K = {self.k:.4g};", f"const float IR_P = {self.p:.4g};"]


def fit_ir(pairs: list[tuple[float, float]], source: str | None = None) -> IrCurve:
    """The power law through (true cm, volts) pairs: two distances at least, each
    counted once by its median voltage; an error when the fit is no Sharp's."""
    by_distance: dict[float, list[float]] = {}
    for true_cm, volts in pairs:
        if volts > IR_FLOOR_V:
            by_distance.setdefault(true_cm, []).append(volts)
    points = tuple((d, statistics.median(v)) for d, v in sorted(by_distance.items()))
    if len(points) < 2:
        raise InputError(
            Problem(
                f"need readings above {IR_FLOOR_V:g} V at two true distances at least",
                source=source,
            )
        )
    xs = [math.log(v) for _, v in points]
    ys = [math.log(d) for d, _ in points]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    spread = sum((x - mx) ** 2 for x in xs)
    if spread == 0:
        raise InputError(Problem("every distance gave the same voltage", source=source))
    p = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / spread
    curve = IrCurve(math.exp(my - p * mx), p, points)
    if not P_RANGE[0] <= p <= P_RANGE[1]:
        raise InputError(
            Problem(
                f"the fit gives p = {p:.3g}, unlike a Sharp's ({P_RANGE[0]:g} to "
                f"{P_RANGE[1]:g}): check that true_cm and volts are not swapped",
                source=source,
            )
        )
    return curve
