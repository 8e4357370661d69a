"""A profile's relationships: how the robot feels about each kind of counterpart (the
dislike curve, personal space, the two thresholds, gains), and where each stands on the
closeness scale, rising strictly stranger < acquaintance < friend < partner. What lies
between two of them is ``closeness.relationship_at``."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import Field, field_validator, model_validator

from avoidctl.config.fields import (
    MAX_DISLIKE,
    Decay,
    Dislike,
    Gain,
    NonNegative,
    Positive,
    Speed,
    StrictModel,
)
from avoidctl.step.names import RelationshipName

# least close first: the paper's own list
ORDER = tuple(RelationshipName)
DEFAULT_CLOSENESS = {
    RelationshipName.stranger: 0.0,
    RelationshipName.acquaintance: 1 / 3,
    RelationshipName.friend: 2 / 3,
    RelationshipName.partner: 1.0,
}


def own_closeness(rel: Relationship, name: RelationshipName) -> float:
    return DEFAULT_CLOSENESS[name] if rel.closeness is None else rel.closeness


def closeness_of(rels: Relationships, name: RelationshipName) -> float:
    """The closeness of a named relationship: as its profile sets it, else the default."""
    return own_closeness(rels.get(name), name)


def check_closer(rel: Relationship, name: RelationshipName, before: dict[str, Any]) -> Relationship:
    """``rel`` (``name``'s) when it is closer than the relationship before it in ORDER
    (skipped when that one did not validate): the scale rises strictly."""
    previous = ORDER[ORDER.index(name) - 1]
    other = before.get(previous.value)
    if other is None:
        return rel
    mine, theirs = own_closeness(rel, name), own_closeness(other, previous)
    if not mine > theirs:
        given = "" if rel.closeness is not None else " (its default)"
        raise ValueError(
            f"closeness {mine:.4g}{given} must be greater than the {previous.value}'s "
            f"{theirs:.4g}: it rises stranger < acquaintance < friend < partner"
        )
    return rel


def scale(rels: Relationships) -> list[tuple[float, RelationshipName]]:
    """The named relationships' closeness, least close first."""
    return [(closeness_of(rels, name), name) for name in ORDER]


class Anchor(StrictModel):
    """A point the dislike curve passes through: n at a distance."""

    distance_cm: NonNegative
    n: Dislike


class Relationship(StrictModel):
    """How the robot feels about one kind of counterpart."""

    a: Dislike | None = Field(None, description="n = a*exp(b*d): dislike at 0 cm")
    b: Annotated[float, Field(lt=0)] | None = Field(
        None, description="n = a*exp(b*d): negative, per cm"
    )
    anchors: tuple[Anchor, Anchor] | None = Field(
        None, description="two points {distance_cm, n} to fit a and b from, instead of a, b"
    )
    personal_space_cm: Positive = Field(description="n is 0 at and beyond this distance")
    tolerance: Dislike = Field(description="e_th: endurance below it, avoidance above")
    max_dislike: Dislike = Field(description="e_max: avoidance intensity is s/e_max")
    decay: Decay | None = Field(None, description="overrides the profile's decay")
    amplitude_gain: Gain = Field(
        1.0,
        description="multiplies the size of both motions: the endurance's amplitude and the "
        "avoidance's excursion from neutral",
    )
    speed_gain: Gain = Field(
        1.0,
        description="multiplies the avoidance's speed (a slower one plays longer); the "
        "endurance keeps its tempo and speed",
    )
    approach_gain: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0,
        description="k in n = a*exp(b*d)*(1 + k*v/v_ref), v the approach speed: how much a "
        "hand coming closer fast adds to the dislike; 0 (the default) is the paper's n",
    )
    approach_ref_cm_s: Speed = Field(
        100.0, description="v_ref (cm/s): at this approach speed n is (1 + k) times n at rest"
    )
    closeness: Annotated[float, Field(ge=0, le=1)] | None = Field(
        None,
        description="its place on the closeness scale, rising stranger < acquaintance < "
        "friend < partner; default 0, 1/3, 2/3, 1 (avoidctl.config.closeness)",
    )

    @field_validator("max_dislike")
    @classmethod
    def _above_tolerance(cls, value: float, info: Any) -> float:
        tolerance = info.data.get("tolerance")
        if tolerance is not None and value <= tolerance:
            raise ValueError(
                f"max_dislike (e_max) must be greater than tolerance (e_th = {tolerance:g})"
            )
        return value

    @model_validator(mode="after")
    def _one_curve(self) -> Relationship:
        has_ab = self.a is not None or self.b is not None
        if has_ab and self.anchors is not None:
            raise ValueError("give either a and b, or anchors, not both")
        if self.anchors is None and (self.a is None or self.b is None):
            raise ValueError("give both a and b, or two anchors")
        if self.anchors is not None:
            try:
                a, _ = self.curve()
            except (OverflowError, ZeroDivisionError):
                a = math.inf
            if not a <= MAX_DISLIKE:
                raise ValueError(
                    f"the anchors give a = {a:g} (n at 0 cm), more than {MAX_DISLIKE:g}: "
                    "put them closer together in n, or nearer"
                )
        return self

    @field_validator("anchors")
    @classmethod
    def _anchors_fit(cls, anchors: tuple[Anchor, Anchor] | None) -> tuple[Anchor, Anchor] | None:
        if anchors is not None:
            near, far = sorted(anchors, key=lambda p: p.distance_cm)
            if near.distance_cm == far.distance_cm:
                raise ValueError("the two anchors must be at different distances")
            if near.n <= far.n:
                raise ValueError("the nearer anchor must have the larger n (dislike grows closer)")
        return anchors

    def curve(self) -> tuple[float, float]:
        """(a, b): as given, or fitted exactly through the two anchors."""
        if self.anchors is None:
            assert self.a is not None and self.b is not None
            return self.a, self.b
        (d1, n1), (d2, n2) = ((p.distance_cm, p.n) for p in self.anchors)
        b = math.log(n1 / n2) / (d1 - d2)
        return n1 / math.exp(b * d1), b


class Relationships(StrictModel):
    stranger: Relationship
    acquaintance: Relationship
    friend: Relationship
    partner: Relationship

    @field_validator("acquaintance", "friend", "partner")
    @classmethod
    def _closer(cls, rel: Relationship, info: Any) -> Relationship:
        return check_closer(rel, RelationshipName(info.field_name), info.data)

    def get(self, name: RelationshipName) -> Relationship:
        rel: Relationship = getattr(self, name.value)
        return rel
