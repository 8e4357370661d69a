"""The tables ``study export`` writes, described once: each fixed column's meaning, unit and
type, the kinds of the events table and the codes of a trial's end. The export writes its
columns from these descriptions and its codebook from the same ones, so that a table and
its codebook cannot tell two stories. (Here, below the study file, as the study file's
check keeps a questionnaire item from taking an export column's name.)"""

from __future__ import annotations

import re
import signal
from dataclasses import dataclass
from typing import Literal

Kind = Literal["string", "integer", "number", "boolean"]


@dataclass(frozen=True, slots=True)
class Column:
    """One column of an exported table: its name, its cells' type, their unit (None: no
    unit) and what a cell means."""

    name: str
    type: Kind
    unit: str | None
    meaning: str


KEYS = (
    Column("participant", "string", None, "the participant's ID (the folder under data/)"),
    Column("position", "integer", None, "the trial's place in the participant's sequence, from 1"),
    Column("condition", "string", None, "the condition the trial ran, as its sidecar says"),
    Column("attempt", "integer", None, "1 for the first run of the place; 2, 3 for redos"),
)
SETTINGS = (
    Column(
        "relationship",
        "string",
        None,
        "who approached: a relationship's name, or a closeness in [0, 1]; the condition's, "
        "else the profile's own (as the trial's sidecar says)",
    ),
    Column(
        "dominance",
        "string",
        None,
        "the Dominance the trial ran with (low, medium, high): the condition's, else the profile's",
    ),
    Column(
        "audience",
        "integer",
        "people",
        "how many people watched at the trial's start: the condition's, else the run's; "
        "the experimenter's keys may change it during the trial (audience_change events)",
    ),
)
FIGURES = (
    Column("profile_sha256", "string", None, "SHA-256 of the profile file the trial ran with"),
    Column("started_at", "string", "ISO 8601", "when the run started (UTC)"),
    Column("duration_s", "number", "s", "from the first frame's start to the last frame's end"),
    Column(
        "complete",
        "boolean",
        None,
        "true when the trial ran to its end (an interrupted attempt is false, and redone)",
    ),
    Column("end_reason", "string", None, "why the trial ended: a code of end_reasons"),
    Column("end_detail", "string", None, "the run's own words for its end, from its sidecar"),
    Column(
        "first_avoid_time_s",
        "number",
        "s",
        "the trial time of the first avoidance shown (empty: none), from the trial's replay",
    ),
    Column("avoid_count", "integer", None, "how many avoidances the robot showed"),
    Column("mean_intensity", "number", "0-1", "the mean intensity of the avoidances shown"),
    Column("endurance_share", "number", "share", "the share of frames in the endurance phase"),
    Column("marks", "integer", None, "how many marks the trial has (mark events)"),
    Column(
        "mark_times_s",
        "string",
        "s",
        "the marks' trial times joined with ';' (the events table has one row each)",
    ),
    Column("notes", "string", None, "the notes' texts joined with ' | ' (one row each: events)"),
    Column("design", "string", None, "the version of the study design the trial ran under"),
    Column(
        "in_design",
        "boolean",
        None,
        "false when the trial is outside today's design (its condition edited or removed, "
        "its place moved, an earlier design version)",
    ),
    Column(
        "problem",
        "string",
        None,
        "what of the trial could not be used (a torn row, no sidecar); empty: none",
    ),
)
LOG = Column(
    "log", "string", "path", "the trial's frame log, relative to this table's folder (as fit reads)"
)
# the trials table: KEYS, SETTINGS, one column per --set key, FIGURES, the items, LOG
TRIAL_COLUMNS = (*KEYS, *SETTINGS, *FIGURES, LOG)

EVENT_KINDS = {
    "mark": "a mark (space key, or a simulated participant): value is its number K, 1 first",
    "note": "a note the experimenter typed: value is its text",
    "audience_change": "the audience set by a key 0-9: value is how many people watch now",
    "felt_avoidance": "an avoidance the robot felt, shown or masked: value is its motion",
    "shown_avoidance": "an avoidance the robot showed: value is its motion",
    "masked_avoidance": "an avoidance felt and held back before an audience: value is the "
    "motion shown instead",
    "trial_end": "the trial ended after this frame: value is its end_reasons code",
}
EVENT_COLUMNS = (
    *KEYS,
    Column("frame", "integer", None, "the frame the event belongs to (the log's frame column)"),
    Column(
        "time_s",
        "number",
        "s",
        "the event's trial time (a trial_end: when the run ended, one frame after the last)",
    ),
    Column("kind", "string", None, "what happened: a code of event_kinds"),
    Column("value", "string", None, "what the kind says of it (event_kinds)"),
    Column("intensity", "number", "0-1", "an avoidance's intensity; empty for other kinds"),
    Column("s", "number", None, "the dislike s when an avoidance fired; empty for other kinds"),
)

END_KEY_REASON = "the experimenter's key"
SETTLED_REASON = "{:g} s after the first avoidance"  # settle_s
END_REASONS = {
    "duration": "ran for the trial's whole duration_s",
    "settled": "ended settle_s after the first avoidance",
    "end_key": "the experimenter ended it with the end key (e)",
    "ros2_stop": "ended when asked on the ROS 2 node's stop topic",
    "interrupted": "stopped by Ctrl-C (SIGINT)",
    "terminated": "stopped by SIGTERM",
    "hangup": "stopped as its terminal closed (SIGHUP)",
    "quit": "stopped by SIGQUIT",
    "sensor_lost": "the sensor was lost and did not come back in time",
    "arm_lost": "the arm reported a fault or was lost",
    "log_failed": "the log or its sidecar could not be written (a full disk, say)",
    "failed": "stopped by an error of avoidctl's",
    "not_ended": "the run never wrote its end (killed outright, a power cut)",
    "other": "an end this version of avoidctl has no code for (end_detail says it)",
}
_ENDED_WELL = {
    "duration": "duration",
    END_KEY_REASON: "end_key",
    "ros2-stop": "ros2_stop",
}
_BY_STATUS = {  # `avoidctl run`'s exit statuses
    1: "failed",
    3: "sensor_lost",
    4: "arm_lost",
    5: "log_failed",
    128 + signal.SIGINT: "interrupted",
    128 + signal.SIGTERM: "terminated",
    128 + signal.SIGHUP: "hangup",
    128 + signal.SIGQUIT: "quit",
}
_SETTLED = re.compile(re.escape(SETTLED_REASON).replace(r"\{:g\}", r"[0-9.e+-]+"))


def end_code(reason: object, exit_status: object) -> str:
    """The code of a run's end from its sidecar's ``end_reason`` and ``exit_status``."""
    if not isinstance(reason, str) or isinstance(exit_status, bool):
        return "not_ended"
    if exit_status == 0:
        if _SETTLED.fullmatch(reason):
            return "settled"
        return _ENDED_WELL.get(reason, "other")
    return _BY_STATUS.get(exit_status, "other") if isinstance(exit_status, int) else "other"
