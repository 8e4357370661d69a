"""Names shared by the models, the CLI and the figures without importing pydantic at
start-up: the relationships (by name, or by closeness), the Dominance levels, and Hall's
proxemic zones."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class RelationshipName(StrEnum):
    stranger = "stranger"
    acquaintance = "acquaintance"
    friend = "friend"
    partner = "partner"


@dataclass(frozen=True, slots=True)
class RelationshipChoice:
    """A relationship as the user gives it: by name (``friend``) or by its closeness, a
    number in [0, 1] on the profile's scale (``0.5``); exactly one of the two. The
    profile resolves it (``avoidctl.config.closeness``): a name is that relationship, a
    closeness the one of that name there, else a blend of its two neighbours."""

    name: RelationshipName | None = None
    closeness: float | None = None

    def __post_init__(self) -> None:
        if (self.name is None) == (self.closeness is None):
            raise ValueError("a relationship is given by a name or by a closeness, not both")
        if self.closeness is not None and not (
            math.isfinite(self.closeness) and 0.0 <= self.closeness <= 1.0
        ):
            raise ValueError(f"a closeness is a number in [0, 1], not {self.closeness!r}")

    @classmethod
    def of(cls, given: RelationshipName | RelationshipChoice) -> RelationshipChoice:
        return given if isinstance(given, RelationshipChoice) else cls(name=given)

    @property
    def value(self) -> str | float:
        """The name's text, or the closeness as a number (what the JSON and sidecar hold)."""
        if self.name is not None:
            return self.name.value
        assert self.closeness is not None
        return self.closeness

    def __str__(self) -> str:
        return self.name.value if self.name is not None else f"closeness {self.closeness:g}"


class Dominance(StrEnum):
    low = "low"
    medium = "medium"
    high = "high"


# People watching (honne and tatemae): more than this is a typo, not a crowd.
MAX_AUDIENCE = 1000

# Hall's proxemic zones, near and far bound in cm.
HALL_ZONES_CM: dict[str, tuple[float, float]] = {
    "intimate": (0.0, 46.0),
    "personal": (46.0, 122.0),
    "social": (122.0, 366.0),
    "public": (366.0, 762.0),
}

# The myCobot 280 Pi talks to its Atom controller on this port (pymycobot's PI_PORT).
PI_ARM_PORT = "/dev/ttyAMA0"
FOXGLOVE_ADDRESS = "127.0.0.1:8765"  # run --foxglove: the Foxglove app's usual address
