"""Distances over time for the virtual Arduino: the built-in scenes, or any distance log."""

from __future__ import annotations

import math
from pathlib import Path

from avoidctl.errors import InputError, Problem
from avoidctl.step.rate import FPS


def _ramp(start: float, end: float, seconds: float) -> list[float]:
    n = round(seconds * FPS)
    return [start + (end - start) * (i + 1) / n for i in range(n)]


def _hold(distance: float, seconds: float) -> list[float]:
    return [distance] * round(seconds * FPS)


def approach() -> list[float | None]:
    """A person walks in from 3 m, holds a hand at 30 cm, then at 10 cm, then leaves."""
    return [
        *_hold(300.0, 1.0),
        *_ramp(300.0, 30.0, 2.0),
        *_hold(30.0, 3.0),
        *_ramp(30.0, 10.0, 0.5),
        *_hold(10.0, 2.5),
        *_ramp(10.0, 400.0, 1.0),
        *_hold(400.0, 3.0),
    ]


# The sensors of ``side`` are in a row across the robot's front, SENSOR_SPACING_CM apart;
# each hears a hand inside its cone (CONE_HALF_ANGLE_DEG, the HC-SR04's ~15 degrees, and
# the hand's own half-width) and the wall WALL_CM away otherwise.
SENSOR_SPACING_CM = 15.0
CONE_HALF_ANGLE_DEG = 15.0
HAND_HALF_WIDTH_CM = 5.0
WALL_CM = 400.0


def side(sensors: int = 3) -> list[tuple[float | None, ...]]:
    """A hand comes in from the side (sensor 1's) at 25 cm in front, so sensor 1 sees it
    first and the others one after another; it stops in front of the middle, comes
    closer to 10 cm, holds, and goes back out the way it came."""
    lateral = [(k - (sensors - 1) / 2) * SENSOR_SPACING_CM for k in range(sensors)]
    path = [
        *zip(_hold(-90.0, 1.0), _hold(25.0, 1.0), strict=True),
        *zip(_ramp(-90.0, 0.0, 3.0), _hold(25.0, 3.0), strict=True),
        *zip(_hold(0.0, 2.0), _hold(25.0, 2.0), strict=True),
        *zip(_hold(0.0, 1.0), _ramp(25.0, 10.0, 1.0), strict=True),
        *zip(_hold(0.0, 2.0), _hold(10.0, 2.0), strict=True),
        *zip(_ramp(0.0, -90.0, 1.5), _hold(10.0, 1.5), strict=True),
        *zip(_hold(-90.0, 2.0), _hold(10.0, 2.0), strict=True),
    ]
    return [tuple(_heard(x, ahead, at) for at in lateral) for x, ahead in path]


def _heard(hand_x: float, ahead_cm: float, sensor_x: float) -> float:
    """What a sensor at ``sensor_x`` measures of a hand at (``hand_x``, ``ahead_cm``)."""
    reach = ahead_cm * math.tan(math.radians(CONE_HALF_ANGLE_DEG)) + HAND_HALF_WIDTH_CM
    if abs(hand_x - sensor_x) > reach:
        return WALL_CM
    return math.hypot(hand_x - sensor_x, ahead_cm)


SCENES = ("approach", "side")


def load_scene(
    name_or_csv: str, sensors: int = 1
) -> list[float | None] | list[tuple[float | None, ...]]:
    """A built-in scene by name (for ``sensors`` of them), or the distances of a CSV
    distance log (seen alike by every sensor)."""
    if name_or_csv == "approach":
        return approach()
    if name_or_csv == "side":
        return side(sensors)
    path = Path(name_or_csv)
    if path.suffix.lower() != ".csv":
        names = ", ".join(SCENES)
        raise InputError(
            Problem(f"expected a scene name ({names}) or a .csv distance log", field="--scenario")
        )
    from avoidctl.records.distance_log import read_distance_log

    return read_distance_log(path).readings
