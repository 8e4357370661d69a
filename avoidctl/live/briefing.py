"""What people are told before a run, as the paper's ethics section asks: who the robot
is, who it thinks you are, and what it will do and when, in plain words from the model."""

from __future__ import annotations

import numpy as np

from avoidctl.config.pipeline import Pipeline
from avoidctl.step.model import State, advance
from avoidctl.step.rate import FPS

DISTANCES_CM = (10.0, 30.0, 50.0)
HORIZON_S = 30


def _words(name: str) -> str:
    return name.replace("_", " ")


def frames_to_avoidance(
    pipeline: Pipeline, distances_cm: tuple[float, ...]
) -> dict[str, int | None]:
    """For a hand held still at each distance: the frame the first avoidance fires at
    (within 30 s), or None when the robot endures it for good."""
    out: dict[str, int | None] = {}
    for distance in distances_cm:
        _, frames = advance(pipeline.params, State(), [distance] * (HORIZON_S * FPS))
        fired = np.flatnonzero(frames.fired)
        out[f"{distance:g}"] = frames.first + int(fired[0]) if len(fired) else None
    return out


def briefing(pipeline: Pipeline) -> list[str]:
    p = pipeline.params
    profile = pipeline.setup.loaded.profile
    lines = [
        f"Personality: {profile.name}, Dominance {pipeline.dominance.value}; "
        f"it treats you as a {pipeline.relationship.value}.",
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
    lines.append(
        "To stop: Ctrl-C. The arm returns slowly to its neutral pose and stays powered and held."
    )
    return lines
