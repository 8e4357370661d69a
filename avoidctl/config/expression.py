"""The profile's ``expression`` section (honne and tatemae: avoidctl.step.expression) and
its ``long_term`` section (strain: avoidctl.step.windows), validated, and made into the
step's parameters for one relationship, named or at a closeness.

Both are off unless ``enabled: true``, so a profile without them, or with them off, runs
the paper's model. Along the closeness scale the masking blends linearly between the two
neighbouring relationships; the masked motion is the nearer one's.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Annotated

from pydantic import Field

from avoidctl.config.fields import StrictModel
from avoidctl.config.relationship import Relationships, scale
from avoidctl.step.expression import Expression
from avoidctl.step.names import RelationshipChoice, RelationshipName
from avoidctl.step.rate import FRAME_S
from avoidctl.step.windows import LongTerm

Share = Annotated[float, Field(ge=0, le=1)]


class Masking(StrictModel):
    """How much an audience hides of what the robot feels toward one relationship."""

    shown: Share = Field(
        1.0,
        description="share of the felt endurance shown before a full audience (1: all of it)",
    )
    threshold_raise: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0,
        description="before a full audience an avoidance shows only above "
        "e_th * (1 + threshold_raise); 0: when it is felt",
    )
    masked_motion: str = Field(
        "glance_away",
        min_length=1,
        description="the avoidance-kind motion shown for an avoidance felt but held back",
    )


class ExpressionSection(StrictModel):
    """Honne and tatemae: the public face given the audience (people watching)."""

    enabled: bool = Field(False, description="off: what is shown is what is felt")
    audience_full: Annotated[int, Field(ge=1, le=100)] = Field(
        3, description="people watching at which the masking is complete"
    )
    audience_exponent: Annotated[float, Field(gt=0, le=1)] = Field(
        0.5,
        description="the audience's weight is min(1, (A / audience_full) ** this): each "
        "further watcher adds less (social impact theory, Latane 1981)",
    )
    stranger: Masking = Masking()
    acquaintance: Masking = Masking()
    friend: Masking = Masking()
    partner: Masking = Masking()

    def get(self, name: RelationshipName) -> Masking:
        masking: Masking = getattr(self, name.value)
        return masking

    def masked_motions(self) -> list[str]:
        return sorted({self.get(name).masked_motion for name in RelationshipName})


class LongTermSection(StrictModel):
    """Strain: repeated near-threshold dislike lowers the tolerance, rest restores it."""

    enabled: bool = Field(False, description="off: e_th stays the relationship's")
    near_fraction: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.8, description="strain grows (1 per second) while s > near_fraction * e_th"
    )
    gain_per_s: Annotated[float, Field(ge=0, le=1)] = Field(
        0.01, description="k in e_th_eff = e_th * max(floor, 1 - k * strain)"
    )
    half_life_s: Annotated[float, Field(ge=1, le=30 * 86400)] = Field(
        300.0, description="strain halves in this many seconds (also between runs)"
    )
    floor: Annotated[float, Field(gt=0, le=1)] = Field(
        0.6, description="e_th_eff never falls below floor * e_th"
    )

    def retain(self) -> float:
        """The share of strain kept from one frame to the next."""
        return float(0.5 ** (FRAME_S / self.half_life_s))


def long_term_of(lt: LongTermSection) -> LongTerm | None:
    if not lt.enabled:
        return None
    return LongTerm(lt.near_fraction, lt.gain_per_s, lt.retain(), lt.floor)


def masking_at(
    section: ExpressionSection, rels: Relationships, choice: RelationshipChoice
) -> Masking:
    """The masking for a named relationship, or blended at a closeness between two on the
    scale of ``rels``."""
    if choice.name is not None:
        return section.get(choice.name)
    assert choice.closeness is not None
    c = choice.closeness
    points = scale(rels)
    for (at0, name0), (at1, name1) in itertools.pairwise(points):
        if at0 <= c <= at1:
            m0, m1 = section.get(name0), section.get(name1)
            t = (c - at0) / (at1 - at0)
            return Masking(
                shown=(1 - t) * m0.shown + t * m1.shown,
                threshold_raise=(1 - t) * m0.threshold_raise + t * m1.threshold_raise,
                masked_motion=m0.masked_motion if t < 0.5 else m1.masked_motion,
            )
    raise AssertionError("closeness is checked against the scale before this")


def expression_of(
    section: ExpressionSection,
    rels: Relationships,
    choice: RelationshipChoice,
    masked_frames: Callable[[float], int],
) -> Expression | None:
    """The step's expression parameters, or None when the section is off."""
    if not section.enabled:
        return None
    m = masking_at(section, rels, choice)
    return Expression(
        m.shown,
        m.threshold_raise,
        section.audience_full,
        section.audience_exponent,
        m.masked_motion,
        masked_frames,
    )
