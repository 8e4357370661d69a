"""``avoidctl study export``: one row per trial attempt, ready for pandas or R.

The per-trial figures are replay's own: each trial's log is replayed under its sidecar
exactly as ``avoidctl replay LOG --json`` replays it (the stored profile and motion
files, the run's --set values, relationship, Dominance, calibration and reloads), and
the row takes ``duration_s`` and ``Summary.stats()`` from that replay. An interrupted
attempt is a row too, with ``complete`` false, so that nothing the participant saw is
silently left out.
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
from pathlib import Path
from typing import Any

from avoidctl.analysis.replay.settings import as_run
from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.study import EXPORT_COLUMNS, LoadedStudy
from avoidctl.errors import InputError, Problem, require_extra
from avoidctl.records.distance_log import read_distance_log
from avoidctl.records.frame_log import torn_note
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


def setting_columns(loaded: LoadedStudy, table: list[dict[str, Any]]) -> list[str]:
    """One column per setting any condition varies, today's or a trial's own (a condition
    edited or removed since), in the order they first appear."""
    seen: dict[str, None] = {}
    for condition in loaded.study.conditions:
        seen.update(dict.fromkeys(condition.settings()))
    known = {*EXPORT_COLUMNS, *item_columns(loaded)}
    for row in table:
        seen.update(dict.fromkeys(key for key in row if key not in known))
    return list(seen)


def item_columns(loaded: LoadedStudy) -> list[str]:
    q = loaded.study.questionnaire
    return [item.id for item in [*q.after_trial, *q.at_end]]


def columns(loaded: LoadedStudy, table: list[dict[str, Any]]) -> list[str]:
    head = ["participant", "position", "condition", "attempt"]
    figures = ["profile_sha256", "started_at", "duration_s", "complete", "end_reason"]
    figures += ["first_avoid_time_s", "avoid_count", "mean_intensity", "endurance_share"]
    tail = ["marks", "mark_times_s", "notes", "design", "in_design", "problem"]
    settings = setting_columns(loaded, table)
    return [*head, *settings, *figures, *tail, *item_columns(loaded), "log"]


def rows(loaded: LoadedStudy) -> tuple[list[dict[str, Any]], list[str]]:
    """Every attempt of every participant's trials, in participant and position order,
    each as it ran (its condition and settings from its own sidecar); and a note for each
    log the table cannot hold whole: left out, as its run has not written its sidecar yet
    (it is running now, or was killed before its first frame); a row without figures, as
    it has no sidecar at all; a row from the whole rows before one torn."""
    by_name = {c.name: c for c in loaded.study.conditions}
    out: list[dict[str, Any]] = []
    notes: list[str] = []
    for participant in participants(loaded):
        at_end = end_answers(loaded, participant) or {}
        for trial in trials(loaded, participant):
            for attempt in trial.attempts:
                if not attempt.recorded:
                    notes.append(f"left out {attempt.log}: its run has not written its sidecar")
                    continue
                settings = attempt.settings
                if settings is None:  # a sidecar of before settings were recorded
                    today = by_name.get(attempt.condition)
                    settings = {} if today is None else today.settings()
                outside = outside_design(loaded, trial, attempt)
                out.append(_row(loaded, trial, attempt, settings, at_end, outside))
                if out[-1]["problem"] is not None:
                    notes.append(f"{attempt.log}: {out[-1]['problem']}")
        for position, condition, attempt_number, log in without_sidecar(loaded, participant):
            notes.append(f"{log}: has no sidecar: listed without figures (settings unknown)")
            out.append(
                {
                    "participant": participant,
                    "position": position,
                    "condition": condition,
                    "attempt": attempt_number,
                    "complete": False,
                    "problem": "no sidecar: its settings are unknown, so it is not replayed",
                    "log": log.relative_to(loaded.folder).as_posix(),
                }
            )
    out.sort(key=lambda row: (row["participant"], row["position"], row["attempt"]))
    return out, notes


def _row(
    loaded: LoadedStudy,
    trial: Trial,
    attempt: Attempt,
    settings: dict[str, Any],
    at_end: dict[str, Any],
    outside: str | None,
) -> dict[str, Any]:
    summary, problem = replayed(attempt.log)
    side = attempt.sidecar
    profile_text = side.get("source", {}).get("profile", {}).get("text", "")
    marks = [m.get("time_s") for m in side.get("marks", []) if isinstance(m, dict)]
    notes = [n.get("text", "") for n in side.get("notes", []) if isinstance(n, dict)]
    answers = attempt.study.get("answers") or {}
    stats = summary.stats()
    return {
        "participant": trial.participant,
        "position": trial.position,
        "condition": attempt.condition,
        "attempt": attempt.attempt,
        **settings,
        "profile_sha256": hashlib.sha256(profile_text.encode()).hexdigest(),
        "started_at": side.get("started_at"),
        "duration_s": summary.duration_s,
        "complete": attempt.complete,
        "end_reason": side.get("end_reason"),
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


def _cell(value: Any) -> str:
    """Empty for none; floats as Python's shortest round-trip text (as replay --json)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def write_csv(loaded: LoadedStudy, table: list[dict[str, Any]], out: Path) -> None:
    """The CSV written whole to ``OUT.partial`` and renamed: no half export passes for one.
    Each ``log`` is relative to the CSV's own folder, as a trials table's are (``avoidctl
    fit`` reads the export as it is)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = columns(loaded, table)
    writer.writerow(names)
    here = out.absolute().parent
    for row in table:
        log = Path(os.path.relpath((loaded.folder / row["log"]).absolute(), here)).as_posix()
        cells = {**row, "log": log}
        writer.writerow([_cell(cells.get(name)) for name in names])
    partial = out.with_name(out.name + ".partial")
    partial.write_text(buffer.getvalue(), encoding="utf-8")
    partial.replace(out)


def write_frames(loaded: LoadedStudy, table: list[dict[str, Any]], out: Path) -> None:
    """Every logged frame of every attempt in one long parquet table, keyed by participant,
    position, condition and attempt (pyarrow, from the ``study`` extra). A torn row is
    not a frame: the whole rows of its log are (the table's ``problem`` says which)."""
    require_extra("study", "--frames")
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    tables = []
    for row in table:
        frames = pacsv.read_csv(
            loaded.folder / row["log"],
            parse_options=pacsv.ParseOptions(invalid_row_handler=lambda _: "skip"),
            convert_options=pacsv.ConvertOptions(strings_can_be_null=True),
        )
        keys = {k: row[k] for k in ("participant", "position", "condition", "attempt")}
        for i, (name, value) in enumerate(keys.items()):
            frames = frames.add_column(i, name, pa.array([value] * frames.num_rows))
        tables.append(frames)
    if not tables:
        raise InputError(Problem("no trial has been run yet", source=str(loaded.data_dir)))
    partial = out.with_name(out.name + ".partial")
    pq.write_table(pa.concat_tables(tables, promote_options="default"), partial)
    partial.replace(out)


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
