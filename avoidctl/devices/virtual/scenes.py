"""Distances over time for the virtual Arduino: the built-in scene, or any distance log."""

from __future__ import annotations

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


SCENES = {"approach": approach}


def load_scene(name_or_csv: str) -> list[float | None]:
    """A built-in scene by name, or the distances of a CSV distance log."""
    if name_or_csv in SCENES:
        return SCENES[name_or_csv]()
    path = Path(name_or_csv)
    if path.suffix.lower() != ".csv":
        names = ", ".join(SCENES)
        raise InputError(
            Problem(f"expected a scene name ({names}) or a .csv distance log", field="--scenario")
        )
    from avoidctl.analysis.distance_log import read_distance_log

    return read_distance_log(path).readings
