"""What people are told before a run, as the paper's ethics section asks: who the robot
is, who it thinks you are, and what it will do and when, in plain words from the model.
Its distances are true ones, whatever the sensor's calibration."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from avoidctl.config.calibration import describe
from avoidctl.config.pipeline import Pipeline
from avoidctl.step.model import State, advance
from avoidctl.step.rate import FPS

DISTANCES_CM = (10.0, 30.0, 50.0)
HORIZON_S = 30


def _words(name: str) -> str:
    return name.replace("_", " ")


def _who(pipeline: Pipeline) -> str:
    rel = pipeline.relationship
    if rel.name is not None:
        article = "an" if rel.name.value[0] in "aeiou" else "a"
        return f"{article} {rel.name.value}"
    return f"someone at closeness {rel.closeness:g} on its scale from stranger to partner"


def frames_to_avoidance(
    pipeline: Pipeline, distances_cm: tuple[float, ...]
) -> dict[str, int | None]:
    """For a hand held still at each true distance: the frame the first avoidance fires at
    (within 30 s), or None when the robot endures it for good. The calibration maps the
    sensor's raw readings to true distances before anything else, so the model is fed
    the true distances with the calibration left out (exactly, where feeding the raw
    reading that maps to one could miss it by a rounding)."""
    params = dataclasses.replace(pipeline.params, scale=1.0, offset_cm=0.0)
    out: dict[str, int | None] = {}
    for distance in distances_cm:
        _, frames = advance(params, State(), [distance] * (HORIZON_S * FPS))
        fired = np.flatnonzero(frames.fired)
        out[f"{distance:g}"] = frames.first + int(fired[0]) if len(fired) else None
    return out


def _sensor(calibration: Mapping[str, Any] | None) -> str:
    if not calibration:
        return "Sensor calibration: none; the distances below are as the sensor reads them."
    return f"Sensor calibration: {describe(calibration)}; the distances below are true distances."


def briefing(
    pipeline: Pipeline,
    calibration: Mapping[str, Any] | None = None,
    *,
    about_sensor: bool = True,
    arm: bool = True,
) -> list[str]:
    """The briefing; ``calibration`` is the run's ({path, scale, offset_cm}, as its sidecar
    records it, or None), named in the second line unless not ``about_sensor``; without an
    ``arm`` (--arm none) the last line says that nothing moves."""
    p = pipeline.params
    profile = pipeline.setup.loaded.profile
    lines = [
        f"Personality: {profile.name}, Dominance {pipeline.dominance.value}; "
        f"it treats you as {_who(pipeline)}.",
        *([_sensor(calibration)] if about_sensor else []),
        f"Closer than {p.personal_space_cm:g} cm it starts to mind; while it endures it shows "
        f"{_words(p.endurance_motion)}, and past its limit it will {_words(p.avoidance_motion)}.",
    ]
    frames = frames_to_avoidance(pipeline, DISTANCES_CM)
    for distance in DISTANCES_CM:
        if distance >= p.personal_space_cm:
            lines.append(f"A hand held at {distance:g} cm: it stays calm.")
            continue
        first = frames[f"{distance:g}"]
        if first is None:
            lines.append(
                f"A hand held at {distance:g} cm: {_words(p.endurance_motion)}, "
                "and it puts up with it."
            )
        else:
            after = f"after {first / FPS:.1f} s"
            lines.append(f"A hand held at {distance:g} cm: {_words(p.avoidance_motion)} {after}.")
    if p.expression is not None:
        masked = _words(p.expression.masked_motion)
        lines.append(
            "With others watching it shows less of what it feels (the times above are with "
            f"nobody watching); an avoidance it holds back, it will {masked}."
        )
    if p.long_term is not None:
        lines.append(
            "Kept near its limit again and again it grows less tolerant, down to "
            f"{p.long_term.floor:.0%} of its limit; rest restores it."
        )
    lines.append(
        "To stop: Ctrl-C. The arm returns slowly to its neutral pose and stays powered and held."
        if arm
        else "To stop: Ctrl-C. No arm (--arm none): nothing moves, its targets are only logged."
    )
    return lines
