"""What a frame shows: its phase, as a name and as the small code frame blocks keep, and
the events a frame log marks.

``masked`` is the public face of an avoidance felt but held back before an audience (a
small, polite motion instead: avoidctl.step.expression); the felt phase is never masked.
"""

from __future__ import annotations

from enum import StrEnum


class Phase(StrEnum):
    idle = "idle"
    endurance = "endurance"
    avoidance = "avoidance"
    masked = "masked"


PHASES = tuple(Phase)
IDLE, ENDURANCE, AVOIDANCE, MASKED = range(len(PHASES))

AVOID_EVENT = "avoid"
MASKED_EVENT = "masked"


def event_of(fired: bool, code: int) -> str:
    """What a frame log's ``event`` says of a frame: that a shown action fires there
    (an avoidance, or a masked one), or nothing."""
    if not fired:
        return ""
    return MASKED_EVENT if code == MASKED else AVOID_EVENT
