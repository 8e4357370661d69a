"""``avoidctl study export``: one row per trial attempt, ready for pandas or R, and one row
per event of each (``--events``).

The per-trial figures are replay's own: each trial's log is replayed under its sidecar
exactly as ``avoidctl replay LOG --json`` replays it (the stored profile and motion
files, the run's --set values, relationship, Dominance, calibration and reloads), and
the row takes ``duration_s`` and ``Summary.stats()`` from that replay, its events the
avoidances felt, shown and masked in it (one replay serves both). Its settings are those
the run recorded: every ``--set`` key of any trial, each with the value this trial ran
with. An interrupted attempt is a row too, with ``complete`` false, so that nothing the
participant saw is silently left out. The columns are those of the codebook
(``config/study_codebook``, ``codebook``), which is written from the same description.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from avoidctl.analysis.replay.settings import as_run
from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.overrides import full_key
from avoidctl.config.study import LoadedStudy
from avoidctl.config.study_codebook import EVENT_KINDS, Column, end_code
from avoidctl.errors import InputError, Problem
from avoidctl.records.distance_log import read_distance_log
from avoidctl.records.frame_log import torn_note, whole_output
from avoidctl.records.sidecar import read_sidecar
from avoidctl.records.study_trials import (
    Attempt,
    Trial,
    end_answers,
    outside_design,
    participants,
    trials,
    without_sidecar,
)


def replayed(log: Path) -> tuple[Summary, str | None]:
    """The trial's log replayed as ``avoidctl replay LOG`` replays it, from its sidecar;
    and what of it could not be used. A row of the log that is torn or cut (a trial
    interrupted as it wrote, a copy cut short) ends it: the whole rows before it are
    replayed, and the problem is said in the row, so that one damaged trial neither stops
    the export nor drops out of it."""
    run = read_sidecar(log)
    if run is None:
        raise InputError(Problem("has no sidecar (.run.json): not a trial avoidctl ran", str(log)))
    settings = as_run(run)
    try:
        distance_log = read_distance_log(log)
        if distance_log.torn_line is None:
            return settings.replay(distance_log), None
        unchecked = dataclasses.replace(settings, check_length=None)  # it has fewer frames
        return unchecked.replay(distance_log), torn_note(distance_log.torn_line)
    except InputError as exc:
        torn = next((p for p in exc.problems if p.source == str(log) and p.line), None)
        if torn is None or torn.line is None or torn.line <= 2:
            raise
    with tempfile.TemporaryDirectory() as folder:
        whole = Path(folder) / log.name
        with log.open("rb") as source, whole.open("wb") as rows_before:
            rows_before.writelines(itertools.islice(source, torn.line - 1))
        unchecked = dataclasses.replace(settings, check_length=None)  # it has fewer frames
        summary = unchecked.replay(read_distance_log(whole))
    return summary, f"line {torn.line}: {torn.message}; the {torn.line - 2} rows before it used"


@dataclass(frozen=True, slots=True)
class Export:
    """What ``study export`` writes: a row per trial attempt, a row per event of each
    (both from the attempt's one replay), the ``--set`` keys any trial ran with (each with
    what set it: a condition's ``set``, the study's), and a note for each log the table
    cannot hold whole."""

    trials: list[dict[str, Any]]
    events: list[dict[str, Any]]
    set_keys: dict[str, list[str]]
    notes: list[str]


def rows(loaded: LoadedStudy) -> Export:
    """Every attempt of every participant's trials, in participant and position order,
    each as it ran (its condition and settings from its own sidecar), with its events;
    and a note for each log the table cannot hold whole: left out, as its run has not
    written its sidecar yet (it is running now, or was killed before its first frame); a
    row without figures, as it has no sidecar at all; a row from the whole rows before
    one torn."""
    ran: list[tuple[Trial, Attempt, dict[str, Any]]] = []
    found: list[tuple[dict[str, Any], list[dict[str, Any]]]] = []
    notes: list[str] = []
    for participant in participants(loaded):
        at_end = end_answers(loaded, participant) or {}
        for trial in trials(loaded, participant):
            for attempt in trial.attempts:
                if attempt.recorded:
                    ran.append((trial, attempt, at_end))
                else:
                    notes.append(f"left out {attempt.log}: its run has not written its sidecar")
        for position, condition, attempt_number, log in without_sidecar(loaded, participant):
            notes.append(f"{log}: has no sidecar: listed without figures (settings unknown)")
            keys = _keys(participant, position, condition, attempt_number)
            row = {**keys, "complete": False, "problem": NO_SIDECAR}
            found.append(({**row, "log": log.relative_to(loaded.folder).as_posix()}, []))
    set_keys: dict[str, list[str]] = {}
    for _, attempt, _ in ran:
        for key, by in _set_by(attempt).items():
            if by not in set_keys.setdefault(key, []):
                set_keys[key].append(by)
    for trial, attempt, at_end in ran:
        outside = outside_design(loaded, trial, attempt)
        found.append(_attempt(loaded, trial, attempt, at_end, outside, list(set_keys)))
        if found[-1][0]["problem"] is not None:
            notes.append(f"{attempt.log}: {found[-1][0]['problem']}")
    found.sort(key=lambda one: (one[0]["participant"], one[0]["position"], one[0]["attempt"]))
    return Export(
        [row for row, _ in found], [e for _, events in found for e in events], set_keys, notes
    )


NO_SIDECAR = "no sidecar: its settings are unknown, so it is not replayed"


def _keys(participant: str, position: int, condition: str, attempt: int) -> dict[str, Any]:
    return {
        "participant": participant,
        "position": position,
        "condition": condition,
        "attempt": attempt,
    }


def _set_by(attempt: Attempt) -> dict[str, str]:
    """Each ``--set`` key the attempt ran with, and what set it: its condition's ``set``
    (the study block's settings), else the study's own."""
    condition = attempt.settings or {}
    overrides = attempt.sidecar.get("overrides")
    out = {}
    for item in overrides if isinstance(overrides, list) else []:
        key = str(item).partition("=")[0].strip()
        where = f"condition {attempt.condition}" if key in condition else "the study's set"
        out[key] = where
    return out


def effective(profile: object, key: str) -> Any:
    """The value of a ``--set`` key in the profile a run ran with (its sidecar's
    ``profile``, after every override); None when the profile has no such value."""
    node = profile
    for part in full_key(key).split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return None if isinstance(node, dict | list) else node


def _attempt(
    loaded: LoadedStudy,
    trial: Trial,
    attempt: Attempt,
    at_end: dict[str, Any],
    outside: str | None,
    set_keys: list[str],
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The attempt's row and its events, from one replay of its log; ``set_keys``: every
    ``--set`` key of any trial, each with the value this one ran with."""
    summary, problem = replayed(attempt.log)
    side = attempt.sidecar
    keys = _keys(trial.participant, trial.position, attempt.condition, attempt.attempt)
    profile_text = side.get("source", {}).get("profile", {}).get("text", "")
    marks = [m.get("time_s") for m in side.get("marks", []) if isinstance(m, dict)]
    notes = [n.get("text", "") for n in side.get("notes", []) if isinstance(n, dict)]
    answers = attempt.study.get("answers") or {}
    recorded = attempt.settings or {}
    stats = summary.stats()
    end = end_code(side.get("end_reason"), side.get("exit_status"))
    row = {
        **keys,
        "relationship": side.get("relationship"),
        "dominance": side.get("dominance"),
        "audience": side.get("audience"),
        **{
            key: recorded.get(key)
            if (value := effective(side.get("profile"), key)) is None
            else value
            for key in set_keys
        },
        "profile_sha256": hashlib.sha256(profile_text.encode()).hexdigest(),
        "started_at": side.get("started_at"),
        "duration_s": summary.duration_s,
        "complete": attempt.complete,
        "end_reason": end,
        "end_detail": side.get("end_reason"),
        "first_avoid_time_s": stats["first_avoid_time_s"],
        "avoid_count": stats["avoid_count"],
        "mean_intensity": stats["mean_intensity"],
        "endurance_share": stats["endurance_share"],
        "marks": len(marks),
        "mark_times_s": ";".join(repr(t) for t in marks),
        "notes": " | ".join(notes),
        "design": attempt.design_version,
        "in_design": outside is None,
        "problem": problem,
        **{item: answers.get(item, at_end.get(item)) for item in item_columns(loaded)},
        "log": attempt.log.relative_to(loaded.folder).as_posix(),
    }
    return row, events(keys, attempt, summary, end)


# a frame's events in this order: what the experimenter did, then what the robot did
KIND_ORDER = {kind: i for i, kind in enumerate(EVENT_KINDS)}
# the sidecar's records of the experimenter's keys: their kind, and the field of their value
KEYED = {
    "marks": ("mark", None),
    "notes": ("note", "text"),
    "audience_changes": ("audience_change", "audience"),
}


def events(
    keys: dict[str, Any], attempt: Attempt, summary: Summary, end: str
) -> list[dict[str, Any]]:
    """The attempt's events: the marks, notes and audience changes its sidecar keeps, the
    avoidances felt, shown and masked in its replay, and its end, in frame order."""
    found = []
    for name, (kind, field) in KEYED.items():
        entries = attempt.sidecar.get(name) or []
        for number, entry in enumerate(entries if isinstance(entries, list) else [], start=1):
            if not isinstance(entry, dict):
                raise InputError(
                    Problem(
                        "expected a record", str(attempt.sidecar_path), field=f"{name}.{number - 1}"
                    )
                )
            value = number if field is None else entry.get(field)
            found.append(
                {
                    **keys,
                    "frame": entry.get("frame"),
                    "time_s": entry.get("time_s"),
                    "kind": kind,
                    "value": value,
                }
            )
    robot = {
        "felt_avoidance": summary.felt,
        "shown_avoidance": summary.avoidances,
        "masked_avoidance": summary.masked,
    }
    for kind, avoidances in robot.items():
        found += [
            {
                **keys,
                "frame": a.frame,
                "time_s": a.time_s,
                "kind": kind,
                "value": a.motion,
                "intensity": a.intensity,
                "s": a.s,
            }
            for a in avoidances
        ]
    ended_s = (summary.first_time_s or 0.0) + summary.duration_s
    found.append(
        {**keys, "frame": summary.frames, "time_s": ended_s, "kind": "trial_end", "value": end}
    )
    return sorted(found, key=lambda e: (e["frame"], KIND_ORDER[e["kind"]]))


def item_columns(loaded: LoadedStudy) -> list[str]:
    return [item.id for item in loaded.study.questionnaire.items]


def _cell(value: Any) -> str:
    """Empty for none; floats as Python's shortest round-trip text (as replay --json)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def write_csv(
    loaded: LoadedStudy, columns: list[Column], table: list[dict[str, Any]], out: Path
) -> None:
    """The table under ``columns`` (a codebook's), written whole to ``OUT.partial`` and
    renamed: no half export passes for one. Each ``log`` is relative to the CSV's own
    folder, as a trials table's are (``avoidctl fit`` reads the export as it is)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = [column.name for column in columns]
    writer.writerow(names)
    here = out.absolute().parent
    for row in table:
        cells = dict(row)
        if "log" in row:
            cells["log"] = Path(
                os.path.relpath((loaded.folder / row["log"]).absolute(), here)
            ).as_posix()
        writer.writerow([_cell(cells.get(name)) for name in names])
    with whole_output(out) as handle:
        handle.write(buffer.getvalue().encode())


def figure(loaded: LoadedStudy, table: list[dict[str, Any]]) -> Any:
    """First-avoidance time and each rated item by condition, one panel each: every
    complete trial a dot, the condition's mean a bar."""
    from avoidctl.analysis.figures.output import pyplot

    plt = pyplot()
    q = loaded.study.questionnaire
    rated = [i for i in [*q.after_trial] if i.kind != "text"]
    panels = [
        ("first_avoid_time_s", "first avoidance (s)", None),
        *((i.id, i.id, i) for i in rated),
    ]
    names = [c.name for c in loaded.study.conditions]
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(7, 2.2 * len(panels)), sharex=True, squeeze=False
    )
    done = [r for r in table if r["complete"]]
    for ax, (key, label, item) in zip(axes[:, 0], panels, strict=True):
        means = []
        for x, name in enumerate(names):
            values = [r[key] for r in done if r["condition"] == name and r.get(key) is not None]
            ax.plot([x] * len(values), values, "o", color="tab:blue", alpha=0.6)
            means.append(sum(values) / len(values) if values else float("nan"))
        ax.bar(range(len(names)), means, color="tab:gray", alpha=0.3)
        ax.set_ylabel(label)
        if item is not None and item.kind == "likert":  # the whole scale, its anchors at the ends
            ticks = list(range(1, item.points + 1))
            low, high = item.anchors or ("", "")
            ax.set_ylim(0.5, item.points + 0.5)
            ax.set_yticks(ticks, [f"{low} 1", *map(str, ticks[1:-1]), f"{high} {item.points}"])
    axes[-1, 0].set_xticks(range(len(names)), names, rotation=20)
    fig.suptitle(f"{loaded.study.title}: by condition ({len(done)} complete trials)")
    fig.tight_layout()
    return fig
