"""Names shared by the models, the CLI and the figures without importing pydantic at
start-up: the relationships, the Dominance levels, and Hall's proxemic zones."""

from enum import StrEnum


class RelationshipName(StrEnum):
    stranger = "stranger"
    acquaintance = "acquaintance"
    friend = "friend"
    partner = "partner"


class Dominance(StrEnum):
    low = "low"
    medium = "medium"
    high = "high"


# Hall's proxemic zones, near and far bound in cm.
HALL_ZONES_CM: dict[str, tuple[float, float]] = {
    "intimate": (0.0, 46.0),
    "personal": (46.0, 122.0),
    "social": (122.0, 366.0),
    "public": (366.0, 762.0),
}

# The myCobot 280 Pi talks to its Atom controller on this port (pymycobot's PI_PORT).
PI_ARM_PORT = "/dev/ttyAMA0"
