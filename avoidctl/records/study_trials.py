"""A study's trials as they are on disk: ``NAME/data/<participant>/<position>-<condition>.csv``
with its sidecar, a redone trial as ``...-2.csv``, ``-3`` and so on.

Whether a trial is done is read from its sidecar's ``study`` block, which the study run
writes in two steps: ``complete`` once the trial ran to its end (false when it was
interrupted), then ``answers`` once the questionnaire is answered. A sidecar with no
``complete`` is a trial the machine never saw end (killed, a power cut): incomplete too.
Nothing here writes a trial; the run, status and export all read trials through this.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from avoidctl.config.study import LoadedStudy
from avoidctl.errors import InputError, Problem

END_FILE = "end.json"  # the answers asked once, after the last trial


class TrialState(StrEnum):
    done = "done"
    unanswered = "unanswered"  # ran to its end; its questionnaire is still to be asked
    incomplete = "incomplete"  # tried, never ran to its end: to be redone
    to_do = "to do"


@dataclass(frozen=True, slots=True)
class Attempt:
    log: Path
    attempt: int
    sidecar: dict[str, Any]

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


@dataclass(frozen=True, slots=True)
class Trial:
    """One place in a participant's sequence and every attempt at it, in order."""

    participant: str
    position: int
    condition: str
    stem: str  # the first attempt's file name without .csv
    attempts: list[Attempt]

    @property
    def state(self) -> TrialState:
        if any(a.complete and a.answered for a in self.attempts):
            return TrialState.done
        if any(a.complete for a in self.attempts):
            return TrialState.unanswered
        return TrialState.incomplete if self.attempts else TrialState.to_do

    def next_log(self, folder: Path) -> Path:
        """The next attempt's log: never one already there."""
        taken = max((a.attempt for a in self.attempts), default=0)
        return folder / (self.stem + ("" if taken == 0 else f"-{taken + 1}") + ".csv")


def participant_dir(loaded: LoadedStudy, participant: str) -> Path:
    return loaded.data_dir / participant


def participants(loaded: LoadedStudy) -> list[str]:
    """The participants with a data folder, in order."""
    folder = loaded.data_dir
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def trials(loaded: LoadedStudy, participant: str) -> list[Trial]:
    """The participant's sequence, each place with the attempts found on disk."""
    sequence = loaded.sequence(participant)
    width = max(2, len(str(len(sequence))))
    folder = participant_dir(loaded, participant)
    out = []
    for position, condition in enumerate(sequence, start=1):
        stem = f"{position:0{width}d}-{condition.name}"
        pattern = re.compile(rf"{re.escape(stem)}(?:-(\d+))?\.csv")
        attempts = []
        if folder.is_dir():
            for log in folder.iterdir():
                found = pattern.fullmatch(log.name)
                if found and log.with_suffix(".json").is_file():
                    number = int(found.group(1) or 1)
                    attempts.append(Attempt(log, number, _sidecar(log.with_suffix(".json"))))
        attempts.sort(key=lambda a: a.attempt)
        out.append(Trial(participant, position, condition.name, stem, attempts))
    return out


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
        data = json.loads(path.read_text(encoding="utf-8"))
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
