"""What people are told before a run, as the paper's ethics section asks: who the robot
is, who it thinks you are, and what it will do and when, in plain words from the model."""

from __future__ import annotations

from avoidctl.model import State, step
from avoidctl.pipeline import Pipeline
from avoidctl.rate import FPS

DISTANCES_CM = (10.0, 30.0, 50.0)
HORIZON_S = 30


def _words(name: str) -> str:
    return name.replace("_", " ")


def briefing(pipeline: Pipeline) -> list[str]:
    p = pipeline.params
    profile = pipeline.setup.loaded.profile
    lines = [
        f"Personality: {profile.name}, Dominance {pipeline.dominance.value}; "
        f"it treats you as a {pipeline.relationship.value}.",
        f"Closer than {p.personal_space_cm:g} cm it starts to mind; while it endures it shows "
        f"{_words(p.endurance_motion)}, and past its limit it will {_words(p.avoidance_motion)}.",
    ]
    for distance in DISTANCES_CM:
        if distance >= p.personal_space_cm:
            lines.append(f"A hand held at {distance:g} cm: it stays calm.")
            continue
        state = State()
        fired = None
        for _ in range(HORIZON_S * FPS):
            state, frame = step(p, state, distance)
            if frame.event:
                fired = frame.frame / FPS
                break
        if fired is None:
            lines.append(
                f"A hand held at {distance:g} cm: {_words(p.endurance_motion)}, "
                "and it puts up with it."
            )
        else:
            lines.append(
                f"A hand held at {distance:g} cm: {_words(p.avoidance_motion)} after {fired:.1f} s."
            )
    lines.append(
        "To stop: Ctrl-C. The arm returns slowly to its neutral pose and stays powered and held."
    )
    return lines
