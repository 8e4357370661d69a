"""Motion files: keyframed endurance and avoidance motions, and how intensity scales them.

A motion is six joint curves in degrees, given as keyframes relative to the neutral
waiting pose (or absolute with ``absolute: true``) and interpolated linearly or with a
minimum-jerk profile. Endurance motions loop and are scaled in amplitude and/or tempo by
s/e_th; avoidance motions play once, faster the higher s/e_max, then return to neutral or
to the endurance they interrupted.
"""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from avoidctl.config import library
from avoidctl.config.fields import StrictModel
from avoidctl.config.profile import Profile
from avoidctl.config.yamlfile import YamlDocument, read_yaml, refuse_other_kind, validate
from avoidctl.errors import InputError, Problem
from avoidctl.step.curve import Curve, Joints
from avoidctl.step.names import RelationshipName
from avoidctl.step.rate import FPS


class Kind(StrEnum):
    endurance = "endurance"
    avoidance = "avoidance"


class Interpolation(StrEnum):
    linear = "linear"
    smooth = "smooth"


MAX_MOTION_S = 60.0  # longer is not a gesture; a keyframe at t=1e7 hung every command
MAX_KEYFRAMES = 1000


class Keyframe(StrictModel):
    t: Annotated[float, Field(ge=0, le=MAX_MOTION_S, description="seconds from the motion's start")]
    joints: Joints = Field(description="J1..J6 degrees: offsets from neutral unless absolute")


class Return(StrictModel):
    """How an avoidance ends: back to the neutral pose or into the endurance it interrupted."""

    to: Literal["neutral", "endurance"] = "endurance"
    duration_s: Annotated[float, Field(gt=0, le=MAX_MOTION_S)] = 1.0


class SpeedRange(StrictModel):
    """pymycobot speed (1-100) at intensity 0 and at intensity 1."""

    min: Annotated[int, Field(ge=1, le=100)]
    max: Annotated[int, Field(ge=1, le=100)]

    @model_validator(mode="after")
    def _ordered(self) -> SpeedRange:
        if self.max < self.min:
            raise ValueError("max must be at least min")
        return self


class Motion(StrictModel):
    name: str = Field(min_length=1)
    kind: Kind
    description: str = Field(min_length=1, description="what the motion expresses, and how")
    absolute: bool = Field(False, description="keyframes are absolute angles, not offsets")
    interpolation: Interpolation = Interpolation.smooth
    keyframes: list[Keyframe] = Field(min_length=2, max_length=MAX_KEYFRAMES)
    approaches_person: bool = Field(
        False, description="moves toward the person: capped by safety.strike_max_speed_pct"
    )
    # endurance
    loop: bool | None = Field(None, description="endurance motions loop (must be true)")
    scales: Literal["amplitude", "tempo", "both"] | None = Field(
        None, description="endurance: what s/e_th scales"
    )
    tempo_range: tuple[float, float] = Field(
        (1.0, 1.0), description="endurance: playback rate at intensity 0 and 1 (tempo scaling)"
    )
    speed_pct: Annotated[int, Field(ge=1, le=100)] | None = Field(
        None, description="endurance: pymycobot speed for its streamed targets"
    )
    # avoidance
    speed: SpeedRange | None = Field(None, description="avoidance: speed range for s/e_max")
    returns: Return | None = Field(None, description="avoidance: how it comes back")

    @field_validator("keyframes")
    @classmethod
    def _times(cls, frames: list[Keyframe]) -> list[Keyframe]:
        if frames[0].t != 0:
            raise ValueError("the first keyframe must be at t = 0")
        for i in range(1, len(frames)):
            if frames[i].t <= frames[i - 1].t:
                raise ValueError(f"keyframe {i + 1}: t must be later than keyframe {i}'s")
        return frames

    @field_validator("tempo_range")
    @classmethod
    def _tempo(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not all(0 < v <= 4 for v in value):
            raise ValueError("tempo rates must be in (0, 4]")
        return value

    @model_validator(mode="after")
    def _kind_fields(self) -> Motion:
        if self.kind is Kind.endurance:
            missing = [k for k in ("loop", "scales", "speed_pct") if getattr(self, k) is None]
            extra = [k for k in ("speed", "returns") if getattr(self, k) is not None]
            if self.loop is False:
                raise ValueError("an endurance motion loops: set loop: true")
        else:
            missing = [k for k in ("speed", "returns") if getattr(self, k) is None]
            extra = [k for k in ("loop", "scales", "speed_pct") if getattr(self, k) is not None]
        if missing:
            raise ValueError(f"a {self.kind.value} motion needs {', '.join(missing)}")
        if extra:
            raise ValueError(f"{', '.join(extra)} do not apply to a {self.kind.value} motion")
        return self

    @property
    def duration_s(self) -> float:
        """Nominal length: the last keyframe's time (plus the return, for an avoidance)."""
        end = self.keyframes[-1].t
        return end + (self.returns.duration_s if self.returns else 0.0)


def curve_of(motion: Motion, neutral: Joints) -> Curve:
    """The motion's keyframes as offsets from ``neutral`` (absolute keyframes less it)."""
    frames = motion.keyframes
    if motion.absolute:
        points = [tuple(q - n for q, n in zip(k.joints, neutral, strict=True)) for k in frames]
    else:
        points = [tuple(k.joints) for k in frames]
    return Curve([k.t for k in frames], points, motion.interpolation is Interpolation.smooth)


class LoadedMotion:
    def __init__(self, motion: Motion, path: Path, doc: YamlDocument) -> None:
        self.motion = motion
        self.path = path
        self.doc = doc
        self.checked: set[tuple[object, ...]] = set()  # envelopes it was found to fit


def resolve_motion_path(name_or_path: str) -> Path:
    return library.resolve("motions", name_or_path, "motion")


def load_motion(name_or_path: str) -> LoadedMotion:
    path = resolve_motion_path(name_or_path)
    doc = read_yaml(path)
    refuse_other_kind(doc, "motion file")
    return LoadedMotion(validate(Motion, doc), path, doc)


def check_in_envelope(loaded: LoadedMotion, profile: Profile) -> None:
    """Reject a motion whose keyframes, at full intensity and the largest amplitude gain of
    any relationship, leave the profile's joint limits, or that starts or ends away from
    neutral; the error names the keyframe and joint."""
    motion, doc = loaded.motion, loaded.doc
    neutral = profile.robot.neutral_deg
    curve = curve_of(motion, neutral)
    gain = max(profile.relationships.get(r).amplitude_gain for r in RelationshipName)
    problems = []
    for i, offset in enumerate(curve.points):
        for j, (off, n, (lo, hi)) in enumerate(
            zip(offset, neutral, profile.safety.joint_limits_deg, strict=True)
        ):
            angle = n + gain * off
            if not lo <= angle <= hi:
                problems.append(
                    doc.problem(
                        ("keyframes", i, "joints", j),
                        f"keyframe {i + 1} (t={motion.keyframes[i].t:g} s) J{j + 1}: neutral "
                        f"{n:g} + {gain:g} x {off:g} = {angle:g} deg is outside the limits "
                        f"[{lo:g}, {hi:g}] of profile {profile.name!r}",
                    )
                )
    problems.extend(_too_fast(loaded, curve, gain, profile.safety.max_step_deg))
    first, last = curve.points[0], curve.points[-1]
    if any(abs(x) > 1e-9 for x in first):
        problems.append(
            doc.problem(("keyframes", 0), "the first keyframe must be the neutral pose")
        )
    if motion.kind is Kind.endurance and any(abs(x) > 1e-9 for x in last):
        problems.append(
            doc.problem(
                ("keyframes", len(curve.points) - 1),
                "an endurance loop must end at the neutral pose (where it starts again)",
            )
        )
    if len(problems) > 4:  # the first few say what is wrong; the rest would drown them
        more = len(problems) - 3
        tail = Problem(f"... and {more} more like these", source=str(loaded.path))
        problems = [*problems[:3], tail]
    if problems:
        raise InputError(problems)


def _too_fast(loaded: LoadedMotion, curve: Curve, gain: float, max_step: float) -> list[Problem]:
    """Segments whose 10 fps samples at full intensity step further than max_step_deg: the
    envelope would slow them, so the motion would not play as designed."""
    motion = loaded.motion
    rate = motion.tempo_range[1] if motion.scales in ("tempo", "both") else 1.0
    problems = []
    n = math.ceil(curve.end_s * FPS / rate)
    previous = curve.at(0.0)
    reported: set[int] = set()
    for i in range(1, n + 1):
        t = min(i * rate / FPS, curve.end_s)
        now = curve.at(t)
        for j, (a, b) in enumerate(zip(previous, now, strict=True)):
            step = gain * abs(b - a)
            segment = next(k for k, kt in enumerate(curve.times) if kt >= t)
            if step > max_step + 1e-9 and segment not in reported:
                reported.add(segment)
                problems.append(
                    loaded.doc.problem(
                        ("keyframes", segment, "t"),
                        f"keyframe {segment} to {segment + 1}: J{j + 1} moves {step:.1f} deg "
                        "in one "
                        f"0.1 s frame at full intensity, more than max_step_deg {max_step:g}; "
                        "give the segment more time",
                    )
                )
        previous = now
    return problems
