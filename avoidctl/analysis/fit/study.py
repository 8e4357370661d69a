"""``fit --study NAME``: a study's trials as fit trials. Each complete attempt of a trial
(``NAME/data/<participant>/<position>-<condition>.csv``) is one: its observed time is
the experimenter's or participant's mark (the first, or ``--mark-index``) in its sidecar,
none when the trial has no such mark; its relationship, ``--set`` values and sensor
calibration are those the run recorded in the sidecar, so that it replays as it ran.
"""

from __future__ import annotations

import math
from pathlib import Path

from avoidctl.analysis.fit.trials import Trial, read_trial_log
from avoidctl.config.study import LoadedStudy, load_study
from avoidctl.errors import InputError, Problem
from avoidctl.records.sidecar import read_sidecar
from avoidctl.records.study_trials import participants, trials


def study_trials(name: Path, mark_index: int) -> tuple[LoadedStudy, list[Trial], list[str]]:
    """The study, its trials, and a line for each attempt left out (and why)."""
    loaded = load_study(name, check_conditions=False)
    out: list[Trial] = []
    left_out: list[str] = []
    for participant in participants(loaded):
        for trial in trials(loaded, participant):
            for attempt in trial.attempts:
                if not attempt.complete:
                    left_out.append(f"{attempt.log}: did not run to its end")
                    continue
                settings = read_sidecar(attempt.log)
                if settings is None:  # trials() lists only attempts with a sidecar
                    continue
                marks = attempt.sidecar.get("marks")
                count = len(marks) if isinstance(marks, list) else 0
                if mark_index > 1 and count < mark_index:  # not "none wanted": not marked
                    left_out.append(f"{attempt.log}: {count} mark(s), no mark {mark_index}")
                    continue
                if settings.relationship.name is None:
                    left_out.append(
                        f"{attempt.log}: a closeness ({settings.relationship.value}), not a "
                        "relationship by name"
                    )
                    continue
                out.append(
                    Trial(
                        read_trial_log(attempt.log, Problem("", str(attempt.log))),
                        _mark(attempt.sidecar.get("marks"), mark_index, settings.sidecar),
                        participant,
                        settings.relationship.name,
                        str(attempt.log),
                        tuple(settings.overrides),
                        settings.calibration,
                    )
                )
    if not out:
        raise InputError(Problem("no complete trial to fit yet", str(loaded.data_dir)))
    return loaded, out, left_out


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
