"""Hand-guided motion authoring: captured poses become a motion file, checked before it
is written, so a recording either yields a valid motion or nothing."""

from __future__ import annotations

import time
from pathlib import Path

from avoidctl.config.motion import check_in_envelope, load_motion
from avoidctl.config.profile import Profile

MIN_GAP_S = 0.5


def capture_time() -> float:
    return time.monotonic()


def recorded_text(
    name: str, kind: str, frames: list[tuple[float, list[float]]], neutral: tuple[float, ...]
) -> str:
    """The motion file: neutral at t = 0, each captured pose (as offsets from neutral) at
    the time it was captured after the previous one (at least 0.5 s), and, for an
    endurance loop, neutral again at the end."""
    t = 0.0
    rows = [(0.0, [0.0] * 6)]
    for gap, angles in frames:
        t += max(gap, MIN_GAP_S)
        rows.append((t, [round(a - n, 2) for a, n in zip(angles, neutral, strict=True)]))
    if kind == "endurance":
        rows.append((t + max(frames[-1][0], MIN_GAP_S), [0.0] * 6))
    lines = [
        "# Recorded by hand with `avoidctl motions record`; offsets from the neutral pose.",
        f"name: {name}",
        f"kind: {kind}",
        "description: >-",
        f"  A hand-guided {kind} motion of {len(frames)} poses. Describe here what it",
        "  expresses, and how.",
        "interpolation: smooth",
    ]
    if kind == "endurance":
        lines += ["loop: true", "scales: amplitude", "speed_pct: 30"]
    else:
        lines += ["speed: {min: 20, max: 50}", "returns: {to: endurance, duration_s: 1.0}"]
    lines.append("keyframes:")
    for t, joints in rows:
        lines.append(f"  - {{t: {round(t, 2)}, joints: [{', '.join(f'{j:g}' for j in joints)}]}}")
    return "\n".join(lines) + "\n"


def write_recorded(
    target: Path, name: str, kind: str, frames: list[tuple[float, list[float]]], profile: Profile
) -> None:
    """Write the motion only if it loads and fits the profile's envelope."""
    tmp = target.with_name(target.name + ".recording.yaml")
    tmp.write_text(recorded_text(name, kind, frames, profile.robot.neutral_deg), encoding="utf-8")
    try:
        check_in_envelope(load_motion(str(tmp)), profile)
    except BaseException:
        tmp.unlink()
        raise
    tmp.replace(target)
