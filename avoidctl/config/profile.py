"""Personality profiles: the paper's parameters as validated data.

A profile holds, per relationship, the momentary-dislike curve n = a·exp(b·d), the
personal-space cut-off and the two thresholds (e_th, e_max); the decay c; the sensor
clamp; the missing-reading policy; and the motions by Dominance (the paper's Table I).
It is validated once at load; code after that only sees these models.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from avoidctl.config import library
from avoidctl.config.expression import ExpressionSection, LongTermSection
from avoidctl.config.fields import Decay, NonNegative, Positive, Speed, StrictModel
from avoidctl.config.profile_new import new_profile as new_profile
from avoidctl.config.relationship import Relationships, closeness_of
from avoidctl.config.sensors import SensorsSection, SensorTimeouts
from avoidctl.config.yamlfile import YamlDocument, read_yaml, refuse_other_kind, validate
from avoidctl.step.curve import Joints
from avoidctl.step.names import Dominance, RelationshipName


class Clamp(StrictModel):
    """The paper's clamp of the HC-SR04 reading."""

    min_cm: NonNegative = Field(2.0, description="the sensor's near limit (HC-SR04: 2 cm)")
    below_min_cm: NonNegative = Field(0.0, description="a reading below min_cm counts as this")
    max_cm: Positive = Field(450.0, description="the sensor's far limit (HC-SR04: 450 cm)")
    above_max_cm: Positive = Field(
        700.0, description="a reading above max_cm counts as this: nobody there"
    )

    @model_validator(mode="after")
    def _ordered(self) -> Clamp:
        if self.max_cm <= self.min_cm:
            raise ValueError("max_cm must be greater than min_cm")
        return self


class MissingReading(StrictModel):
    """What a frame without a reading counts as."""

    hold_s: Annotated[float, Field(ge=0, le=3600)] = Field(
        0.5, description="the last good reading holds this long"
    )
    then_cm: NonNegative = Field(700.0, description="after that: nobody there")


class AfterAvoidance(StrictModel):
    """What firing an avoidance does to s: the two readings of the paper's "one-shot"."""

    mode: Literal["refire", "discharge"] = Field(
        "refire",
        description="refire: s is kept, and another avoidance fires when this one ends while "
        "s is still above e_th; discharge: s is multiplied by factor on the frame it fires",
    )
    factor: Annotated[float, Field(ge=0, lt=1)] | None = Field(
        None, description="discharge only: s is multiplied by this, in [0, 1), when it fires"
    )

    @model_validator(mode="after")
    def _factor_for_discharge(self) -> AfterAvoidance:
        if self.mode == "discharge" and self.factor is None:
            raise ValueError("mode: discharge needs a factor in [0, 1), e.g. factor: 0.3")
        if self.mode == "refire" and self.factor is not None:
            raise ValueError("factor is for mode: discharge; refire keeps s as it is")
        return self


class MotionPair(StrictModel):
    endurance: str = Field(min_length=1, description="a motion file name in motions/")
    avoidance: str = Field(min_length=1, description="a motion file name in motions/")


class MotionsByDominance(StrictModel):
    low: MotionPair
    medium: MotionPair
    high: MotionPair

    def get(self, dominance: Dominance) -> MotionPair:
        pair: MotionPair = getattr(self, dominance.value)
        return pair


# The myCobot 280's joint limits in degrees (pymycobot robot_info, Atom firmware >= 7.3).
HARDWARE_LIMITS_DEG: tuple[tuple[float, float], ...] = (
    (-168, 168),
    (-140, 140),
    (-150, 150),
    (-150, 150),
    (-155, 160),
    (-180, 180),
)

JointRange = tuple[float, float]


class ZoneConvention(StrictModel):
    """n at the near and far bound of a Hall zone (``calibrate curve --zone``)."""

    near: Positive = Field(0.8, description="n at the zone's near bound")
    far: Positive = Field(0.2, description="n at the zone's far bound, below near")

    @model_validator(mode="after")
    def _falls(self) -> ZoneConvention:
        if self.far >= self.near:
            raise ValueError("near must be greater than far: dislike grows closer")
        return self


class Safety(StrictModel):
    """The envelope every joint target passes through before it reaches the arm."""

    joint_limits_deg: tuple[
        JointRange, JointRange, JointRange, JointRange, JointRange, JointRange
    ] = Field(description="[low, high] of J1..J6, within the myCobot 280's own ranges")
    max_speed_pct: Annotated[int, Field(ge=1, le=100)] = Field(
        80, description="no target is sent faster (pymycobot's speed)"
    )
    strike_max_speed_pct: Annotated[int, Field(ge=1, le=100)] = Field(
        50, description="the cap of every motion with approaches_person: true"
    )
    max_step_deg: Annotated[float, Field(gt=0, le=15)] = Field(
        8.0, description="no joint's target moves further than this from one frame to the next"
    )

    @field_validator("joint_limits_deg")
    @classmethod
    def _within_hardware(cls, limits: tuple[JointRange, ...]) -> tuple[JointRange, ...]:
        for j, ((lo, hi), (hw_lo, hw_hi)) in enumerate(
            zip(limits, HARDWARE_LIMITS_DEG, strict=True)
        ):
            if not hw_lo <= lo < hi <= hw_hi:
                raise ValueError(
                    f"J{j + 1} limits [{lo}, {hi}] must be increasing and within the "
                    f"myCobot 280's [{hw_lo}, {hw_hi}]"
                )
        return limits


Metres = Annotated[float, Field(ge=-5, le=5)]
Degrees = Annotated[float, Field(ge=-360, le=360)]


class SensorMount(StrictModel):
    """Where the distance sensor sits on the arm's base: the frame ``avoidctl_sensor``
    (its x axis along the beam, as sensor_msgs/Range has it) relative to ``g_base``, the
    base link of elephantrobotics' myCobot 280 URDF, published on ROS 2's /tf_static so
    that RViz and Foxglove place the Range."""

    xyz_m: tuple[Metres, Metres, Metres] = Field(
        (0.2, 0.0, 0.05), description="the sensor's position in m: x ahead, y left, z up"
    )
    rpy_deg: tuple[Degrees, Degrees, Degrees] = Field(
        (0.0, 0.0, 0.0),
        description="its roll, pitch, yaw in degrees (fixed axes x, y, z; 0 0 0 faces +x)",
    )


class Robot(StrictModel):
    neutral_deg: Joints = Field(description="the neutral waiting pose, J1..J6 in degrees")
    neutral_speed_pct: Annotated[int, Field(ge=1, le=100)] = Field(
        20, description="speed for going to and holding neutral (start, idle, stop)"
    )
    max_servo_temp_c: Annotated[float, Field(gt=0, le=100)] = Field(
        65.0,
        description="a servo hotter than this (degC) stops the run: halt, back to neutral, "
        "held, exit 4",
    )
    sensor_mount: SensorMount = Field(
        SensorMount(), description="where the distance sensor sits relative to the arm's base"
    )


class Profile(StrictModel):
    """A personality: everything that decides when and how the robot avoids."""

    name: str = Field(min_length=1, description="the profile's name (profiles list)")
    description: str = Field("", description="who this robot is, in a sentence")
    relationship: RelationshipName = Field(description="the default relationship")
    dominance: Dominance = Field(description="the robot's Dominance (PAD model)")
    decay: Decay
    clamp: Clamp = Clamp()
    idle_floor: Annotated[float, Field(ge=0, lt=1)] = Field(
        0.01, description="endurance while s > idle_floor * e_th, else idle"
    )
    missing_reading: MissingReading = MissingReading()
    median_window: Annotated[int, Field(ge=1, le=99)] = Field(
        1, description="median over the last N raw readings; 1 = off"
    )
    approach_max_cm_s: Speed = Field(
        300.0, description="a faster approach (cm/s) counts as this: it is the sensor, not a hand"
    )
    after_avoidance: AfterAvoidance = Field(
        AfterAvoidance(), description="what firing an avoidance does to s (default: refire)"
    )
    expression: ExpressionSection = Field(
        ExpressionSection(), description="honne and tatemae: what an audience hides (off)"
    )
    long_term: LongTermSection = Field(
        LongTermSection(), description="strain that lowers e_th near the limit (off)"
    )
    zone_n: ZoneConvention = Field(
        ZoneConvention(), description="n at a Hall zone's near, far bound (calibrate curve --zone)"
    )
    sensors: SensorsSection | None = Field(None, description="several sensors, fused (off: one)")
    sensor: SensorTimeouts = Field(
        SensorTimeouts(), description="how long a run waits on a sensor that sends no reading"
    )
    safety: Safety
    robot: Robot
    relationships: Relationships
    motions: MotionsByDominance

    @field_validator("robot")
    @classmethod
    def _neutral_inside(cls, robot: Robot, info: Any) -> Robot:
        safety = info.data.get("safety")
        if safety is None:
            return robot
        for j, (angle, (lo, hi)) in enumerate(
            zip(robot.neutral_deg, safety.joint_limits_deg, strict=True)
        ):
            if not lo <= angle <= hi:
                raise ValueError(
                    f"neutral_deg J{j + 1} = {angle:g} is outside the joint limits "
                    f"[{lo:g}, {hi:g}] in safety"
                )
        return robot


class LoadedProfile:
    """A validated profile with the file it came from (for messages and reloads) and the
    ``--set`` overrides applied to the file's data to give it."""

    def __init__(
        self, profile: Profile, path: Path, doc: YamlDocument, overrides: tuple[str, ...] = ()
    ) -> None:
        self.profile = profile
        self.path = path
        self.doc = doc
        self.overrides = overrides


def resolve_profile_path(name_or_path: str) -> Path:
    return library.resolve("personalities", name_or_path, "--profile")


def load_profile(name_or_path: str = "default") -> LoadedProfile:
    """Load and validate a profile (overrides and motions: see ``pipeline.load``)."""
    path = resolve_profile_path(name_or_path)
    doc = read_yaml(path)
    refuse_other_kind(doc, "profile")
    return LoadedProfile(validate(Profile, doc), path, doc)


def profile_schema() -> dict[str, Any]:
    """The JSON Schema editors use to check and complete profile files."""
    schema = Profile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "avoidctl personality profile"
    return schema


def resolved(loaded: LoadedProfile) -> dict[str, Any]:
    """Everything a profile decides, with a and b fitted and decays resolved."""
    p = loaded.profile
    rels = {}
    for name in RelationshipName:
        rel = p.relationships.get(name)
        a, b = rel.curve()
        rels[name.value] = {
            "a": a,
            "b": b,
            "personal_space_cm": rel.personal_space_cm,
            "tolerance": rel.tolerance,
            "max_dislike": rel.max_dislike,
            "decay": p.decay if rel.decay is None else rel.decay,
            "amplitude_gain": rel.amplitude_gain,
            "speed_gain": rel.speed_gain,
            "approach_gain": rel.approach_gain,
            "approach_ref_cm_s": rel.approach_ref_cm_s,
            "closeness": closeness_of(p.relationships, name),
        }
    return {
        "name": p.name,
        "description": p.description,
        "path": str(loaded.path),
        "relationship": p.relationship.value,
        "dominance": p.dominance.value,
        "decay": p.decay,
        "clamp": p.clamp.model_dump(),
        "idle_floor": p.idle_floor,
        "missing_reading": p.missing_reading.model_dump(),
        "median_window": p.median_window,
        "approach_max_cm_s": p.approach_max_cm_s,
        "after_avoidance": p.after_avoidance.model_dump(exclude_none=True),
        "expression": p.expression.model_dump(),
        "long_term": p.long_term.model_dump(),
        "robot": p.robot.model_dump(),
        "safety": p.safety.model_dump(),
        "relationships": rels,
        "motions": p.motions.model_dump(),
    }
