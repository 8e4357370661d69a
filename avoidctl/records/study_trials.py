"""A study's trials as they are on disk: ``NAME/data/<participant>/<position>-<condition>.csv``
with its sidecar, a redone trial as ``...-2.csv``, ``-3`` and so on.

A trial is what it was: its position, condition, settings and the study's design are read
from the ``study`` block its run wrote into the sidecar before the first frame, never from
today's study.yaml, which may have changed since. Today's plan says only which condition
each position not yet run will get; a position run under a condition the design no longer
has (edited, removed, or moved in the order) keeps its attempts, marked outside the
design. Whether a trial is done is read from the same block, which the study run writes
in two steps: ``complete`` once the trial ran to its end (false when it was interrupted),
then ``answers`` once the questionnaire is answered. A sidecar with no ``complete`` is a
trial the machine never saw end (killed, a power cut): incomplete too. Nothing here
writes a trial; the run, status, export and fit all read trials through this.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from avoidctl.config.input_files import read_input
from avoidctl.config.study import LoadedStudy
from avoidctl.errors import InputError, Problem
from avoidctl.records.run_files import existing_sidecar, legacy_sidecar, sidecar_for

END_FILE = "end.json"  # the answers asked once, after the last trial


class TrialState(StrEnum):
    done = "done"
    unanswered = "unanswered"  # ran to its end; its questionnaire is still to be asked
    incomplete = "incomplete"  # tried, never ran to its end: to be redone
    to_do = "to do"


@dataclass(frozen=True, slots=True)
class Attempt:
    """One run of a trial: its log, its number among the position's attempts, its sidecar,
    and the condition it ran (as the sidecar says, else as its file name does)."""

    log: Path
    attempt: int
    sidecar: dict[str, Any]
    condition: str
    sidecar_path: Path

    @property
    def study(self) -> dict[str, Any]:
        block = self.sidecar.get("study")
        return block if isinstance(block, dict) else {}

    @property
    def recorded(self) -> bool:
        """The run wrote its sidecar: the trial started (its first frame may follow)."""
        return bool(self.sidecar)

    @property
    def complete(self) -> bool:
        return self.study.get("complete") is True

    @property
    def answered(self) -> bool:
        return isinstance(self.study.get("answers"), dict)

    @property
    def settings(self) -> dict[str, Any] | None:
        """What the condition set when this attempt ran (None: not recorded)."""
        settings = self.study.get("settings")
        return settings if isinstance(settings, dict) else None

    @property
    def design_version(self) -> str | None:
        design = self.study.get("design")
        version = design.get("version") if isinstance(design, dict) else None
        return version if isinstance(version, str) else None


@dataclass(frozen=True, slots=True)
class Trial:
    """One place in a participant's sequence and every attempt at it, in order. ``planned``
    is the condition today's design gives the place (None: the design has no such place
    any more); an attempt may have run another, under an earlier design."""

    participant: str
    position: int
    planned: str | None
    width: int  # digits of the position in file names
    attempts: list[Attempt]

    @property
    def state(self) -> TrialState:
        if any(a.complete and a.answered for a in self.attempts):
            return TrialState.done
        if any(a.complete for a in self.attempts):
            return TrialState.unanswered
        return TrialState.incomplete if self.attempts else TrialState.to_do

    @property
    def condition(self) -> str:
        """The condition the place stands for: the one that ran to its end there, else
        the planned one, else the last tried."""
        ran = [a.condition for a in self.attempts if a.complete]
        if ran:
            return ran[-1]
        return self.planned or self.attempts[-1].condition

    def next_log(self, folder: Path) -> Path:
        """The next attempt's log, for the planned condition: never a name already there
        (a log left without its sidecar keeps its name too)."""
        assert self.planned is not None
        stem = f"{self.position:0{self.width}d}-{self.planned}"
        number = max((a.attempt for a in self.attempts), default=0) + 1
        while True:
            log = folder / (stem + ("" if number == 1 else f"-{number}") + ".csv")
            if not (log.exists() or sidecar_for(log).exists() or legacy_sidecar(log).exists()):
                return log
            number += 1


def participant_dir(loaded: LoadedStudy, participant: str) -> Path:
    return loaded.data_dir / participant


def participants(loaded: LoadedStudy) -> list[str]:
    """The participants with a data folder, in order."""
    folder = loaded.data_dir
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


TRIAL_FILE = re.compile(r"(\d+)-(.+?)(?:-(\d+))?\.csv")


def trials(loaded: LoadedStudy, participant: str) -> list[Trial]:
    """The participant's sequence, each place with the attempts found on disk: today's
    plan, and after it any place run that the plan no longer has."""
    sequence, width = _plan(loaded, participant)
    by_place: dict[int, list[Attempt]] = {}
    for position, attempt in _attempts(participant_dir(loaded, participant), sequence, width):
        by_place.setdefault(position, []).append(attempt)
    last = max([len(sequence), *by_place])
    return [
        Trial(
            participant,
            position,
            sequence[position - 1] if position <= len(sequence) else None,
            width,
            sorted(by_place.get(position, []), key=lambda a: a.attempt),
        )
        for position in range(1, last + 1)
    ]


def _plan(loaded: LoadedStudy, participant: str) -> tuple[list[str], int]:
    """Today's conditions for the participant's places, and the digits of a place in a
    trial file's name."""
    sequence = [c.name for c in loaded.sequence(participant)]
    return sequence, max(2, len(str(len(sequence))))


def _attempts(folder: Path, sequence: list[str], width: int) -> list[tuple[int, Attempt]]:
    """(position, attempt) of every trial log with a sidecar in the folder. The sidecar's
    study block names its position, condition and attempt; a sidecar not yet written (or
    never) leaves the file's name: the planned stems are tried first, as a condition's
    name may end in ``-<digits>`` like an attempt's number."""
    if not folder.is_dir():
        return []
    out = []
    for log in sorted(folder.glob("*.csv")):
        path = existing_sidecar(log)
        if path is None or not path.is_file():
            continue
        sidecar = _sidecar(path)
        block = sidecar.get("study")
        block = block if isinstance(block, dict) else {}
        position, condition, number = (block.get(k) for k in ("position", "condition", "attempt"))
        if not (isinstance(position, int) and isinstance(condition, str)):
            named = _named(log.name, sequence, width)
            if named is None:
                continue
            position, condition, number = named
        if not isinstance(number, int):
            found = TRIAL_FILE.fullmatch(log.name)
            number = int(found.group(3) or 1) if found else 1
        out.append((position, Attempt(log, number, sidecar, condition, path)))
    return out


def _named(name: str, sequence: list[str], width: int) -> tuple[int, str, int] | None:
    """(position, condition, attempt) from a trial file's name alone."""
    for position, condition in enumerate(sequence, start=1):
        stem = f"{position:0{width}d}-{condition}"
        found = re.fullmatch(rf"{re.escape(stem)}(?:-(\d+))?\.csv", name)
        if found:
            return position, condition, int(found.group(1) or 1)
    found = TRIAL_FILE.fullmatch(name)
    return (int(found.group(1)), found.group(2), int(found.group(3) or 1)) if found else None


def without_sidecar(loaded: LoadedStudy, participant: str) -> list[tuple[int, str, int, Path]]:
    """(position, condition, attempt, log) of each trial log in the participant's folder
    that has no sidecar: not a trial that can be replayed (its settings are unknown), but
    never left out unsaid."""
    folder = participant_dir(loaded, participant)
    if not folder.is_dir():
        return []
    sequence, width = _plan(loaded, participant)
    out = []
    for log in sorted(folder.glob("*.csv")):
        named = None if existing_sidecar(log) else _named(log.name, sequence, width)
        if named is not None:
            out.append((*named, log))
    return out


def outside_design(loaded: LoadedStudy, trial: Trial, attempt: Attempt) -> str | None:
    """Why an attempt is not of today's design, or None when it is: its condition is gone
    or sets other values now, the plan gives its place another condition (or none), or
    it ran under another version of the design."""
    by_name = {c.name: c for c in loaded.study.conditions}
    condition = by_name.get(attempt.condition)
    if condition is None:
        return f"condition {attempt.condition} is no longer in the design"
    if attempt.settings is not None and attempt.settings != condition.settings():
        was, now = _settings(attempt.settings), _settings(condition.settings())
        return f"condition {attempt.condition} was {was}, is now {now}"
    if trial.planned != attempt.condition:
        planned = "no such place" if trial.planned is None else trial.planned
        return f"the plan now has {planned} at place {trial.position}"
    version, today = attempt.design_version, loaded.design()["version"]
    if version is not None and version != today:
        return f"it ran under design {version}; study.yaml is design {today} now"
    return None


def outside_design_all(
    loaded: LoadedStudy, participant: str | None = None
) -> list[tuple[Trial, Attempt, str]]:
    """Every attempt (of ``participant``, or of everyone) outside today's design: its
    trial, itself, and why."""
    who = participants(loaded) if participant is None else [participant]
    return [
        (trial, attempt, why)
        for one in who
        for trial in trials(loaded, one)
        for attempt in trial.attempts
        if (why := outside_design(loaded, trial, attempt)) is not None
    ]


def _settings(settings: dict[str, Any]) -> str:
    return ", ".join(f"{key} {value}" for key, value in settings.items()) or "the profile's"


def _sidecar(path: Path) -> dict[str, Any]:
    """A trial's sidecar; empty while its run has not yet written it (the run creates it
    empty, with its log, then writes it before the first frame), or if it never did."""
    try:
        return read_json(path)
    except InputError:
        return {}


def read_json(path: Path) -> dict[str, Any]:
    """A sidecar (or end file) as a mapping; one that is not is the user's error."""
    try:
        data = json.loads(read_input(path, "sidecar"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(Problem(f"cannot read: {exc}", source=str(path))) from None
    if not isinstance(data, dict):
        raise InputError(Problem("expected a JSON object", source=str(path)))
    return data


def end_answers(loaded: LoadedStudy, participant: str) -> dict[str, Any] | None:
    """The answers given at the end, None before they are."""
    path = participant_dir(loaded, participant) / END_FILE
    if not path.is_file():
        return None
    answers = read_json(path).get("answers")
    return answers if isinstance(answers, dict) else None
