"""A study's trials as fit trials, from its folder (``fit --study NAME``) or from its
export (``fit trials.csv``, the table ``study export`` writes). Each complete attempt of a
trial is one; its relationship, ``--set`` values and sensor calibration are those its run
recorded in its sidecar, so that it replays as it ran. Its observed time is chosen by
``--observed``: a mark of the experimenter or participant (``first_mark``, ``mark:K``),
or, in an export, a column. A trial without that observation is left out and said,
unless ``--unmarked no-avoid`` says that an unmarked trial is one where no avoidance
was wanted: a choice of the researcher's, never the default.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from avoidctl.analysis.fit.trials import Trial, read_trial_log, time_cell
from avoidctl.config.study import LoadedStudy, load_study
from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import check_width, opened
from avoidctl.records.sidecar import read_sidecar
from avoidctl.records.study_trials import participants, trials

# the columns that make a table a study export, read as one
EXPORT_KEYS = ("participant", "complete", "mark_times_s", "log")


@dataclass(frozen=True, slots=True)
class Observed:
    """``--observed`` and ``--unmarked``: which time of a trial is when its person wanted
    the avoidance (the ``mark``-th mark, or an export's ``column``), and whether a trial
    without it wanted none (``no_avoid``) or is left out."""

    mark: int | None = 1
    column: str | None = None
    no_avoid: bool = False

    @classmethod
    def parse(cls, text: str, unmarked: str) -> Observed:
        no_avoid = unmarked == "no-avoid"
        if text == "first_mark":
            return cls(1, None, no_avoid)
        if text.startswith("mark:"):
            number = text.removeprefix("mark:")
            if not number.isdigit() or int(number) < 1:
                raise InputError(
                    Problem(f"{text!r}: expected mark:K, K from 1", field="--observed")
                )
            return cls(int(number), None, no_avoid)
        return cls(None, text, no_avoid)

    def describe(self) -> str:
        return f"column {self.column}" if self.column else f"mark {self.mark}"


def study_trials(name: Path, observed: Observed) -> tuple[LoadedStudy, list[Trial], list[str]]:
    """The study, its trials, and a line for each attempt left out (and why)."""
    if observed.column is not None:
        raise InputError(
            Problem(
                f"--observed {observed.column}: a column is of a table; with --study, the "
                "observation is a mark (first_mark, mark:K)",
                field="--observed",
            )
        )
    assert observed.mark is not None
    loaded = load_study(name, check_conditions=False)
    out: list[Trial] = []
    left_out: list[str] = []
    for participant in participants(loaded):
        for trial in trials(loaded, participant):
            for attempt in trial.attempts:
                if not attempt.complete:
                    left_out.append(f"{attempt.log}: did not run to its end")
                    continue
                marks = attempt.sidecar.get("marks")
                time_s = _mark(marks, observed.mark, attempt.sidecar_path)
                found = _run_trial(attempt.log, time_s, participant, observed)
                if isinstance(found, str):
                    left_out.append(found)
                else:
                    out.append(found)
    if not out:
        raise InputError(Problem("no complete trial to fit", str(loaded.data_dir)))
    return loaded, out, left_out


def is_export(header: list[str]) -> bool:
    names = [h.strip().lower() for h in header]
    return all(key in names for key in EXPORT_KEYS)


def export_trials(table: Path, observed: Observed) -> tuple[list[Trial], list[str]]:
    """The complete trials of a ``study export`` table (its ``log`` paths relative to the
    table's folder); a line for each row left out (and why)."""
    source = str(table)
    out: list[Trial] = []
    left_out: list[str] = []
    with opened(table) as handle:
        rows = csv.reader(handle)
        header = [h.strip().lower() for h in next(rows)]
        if observed.column is not None and observed.column not in header:
            raise InputError(
                Problem(
                    f"--observed {observed.column}: no such column (first_mark, mark:K, or "
                    "one of the table's columns)",
                    source,
                    1,
                )
            )
        for row in rows:
            if not any(cell.strip() for cell in row):
                continue
            line = rows.line_num
            check_width(row, len(header), [], source, line, whole=True)
            cells = dict(zip(header, (cell.strip() for cell in row), strict=True))
            log = table.parent / cells["log"]
            if not log.is_file():
                raise InputError(
                    Problem(
                        f"{cells['log']}: no such file (a log's path is relative to the "
                        "table's folder, as study export writes it)",
                        source,
                        line,
                        "log",
                    )
                )
            if cells["complete"] != "true":
                left_out.append(f"{source}:{line}: {cells['log']} did not run to its end")
                continue
            time_s = _observed_cell(cells, observed, source, line)
            found = _run_trial(log, time_s, cells["participant"], observed, f"{source}:{line}")
            if isinstance(found, str):
                left_out.append(found)
            else:
                out.append(found)
    if not out:
        raise InputError(Problem("no complete trial to fit", source))
    return out, left_out


def _observed_cell(
    cells: dict[str, str], observed: Observed, source: str, line: int
) -> float | None:
    """The row's observed time, None when it has none."""
    if observed.column is not None:
        text, field = cells[observed.column], observed.column
    else:
        assert observed.mark is not None
        marks = [m for m in cells["mark_times_s"].split(";") if m]
        text = marks[observed.mark - 1] if len(marks) >= observed.mark else ""
        field = "mark_times_s"
    return time_cell(text, source, line, field, "when it was not observed")


def _run_trial(
    log: Path, time_s: float | None, participant: str, observed: Observed, where: str = ""
) -> Trial | str:
    """A trial avoidctl ran, under its run's settings; or why it is left out."""
    if time_s is None and not observed.no_avoid:
        return (
            f"{log}: no {observed.describe()} (an unmarked trial is left out; --unmarked "
            "no-avoid counts it as one where no avoidance was wanted)"
        )
    settings = read_sidecar(log)
    if settings is None:
        return f"{log}: has no sidecar, so not how it ran"
    if settings.relationship.name is None:
        return f"{log}: a closeness ({settings.relationship.value}), not a relationship by name"
    return Trial(
        read_trial_log(log, Problem("", where or str(log))),
        time_s,
        participant,
        settings.relationship.name,
        where or str(log),
        tuple(settings.overrides),
        settings.calibration,
    )


def _mark(marks: object, index: int, sidecar: Path) -> float | None:
    """The time of the ``index``-th mark (from 1), None when there are fewer."""
    if not isinstance(marks, list):
        return None
    if len(marks) < index:
        return None
    mark = marks[index - 1]
    time_s = mark.get("time_s") if isinstance(mark, dict) else None
    if (
        isinstance(time_s, bool)
        or not isinstance(time_s, (int, float))
        or not math.isfinite(time_s)
    ):
        raise InputError(
            Problem("expected a time in seconds", str(sidecar), field=f"marks.{index - 1}.time_s")
        )
    return float(time_s)
