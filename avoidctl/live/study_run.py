"""``avoidctl study run``: one participant's trials, each through the very loop of ``avoidctl
run`` (``avoidctl.live.run.run``: the same safety, log, sidecar and live view), then the
questionnaire.

A session continues where the participant's data stops: a trial done is never run again,
one that ran to its end but was not yet answered gets its questionnaire, one interrupted
(Ctrl-C, SIGTERM, a lost device, a power cut) keeps its files, marked incomplete, and is
redone under the next free name (``-2``, ``-3``): nothing is overwritten. Between trials
the arm is at neutral (each run ends there).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path
from types import FrameType
from typing import Any

from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.study import Answers, Condition, Item, LoadedStudy, TrialEnd
from avoidctl.config.study_codebook import END_KEY_REASON, SETTLED_REASON
from avoidctl.errors import InputError, Problem
from avoidctl.live.run import run
from avoidctl.live.setup import RunOptions
from avoidctl.live.sim_participant import SimParticipant
from avoidctl.records.participant_lock import participant_lock, spelled_otherwise
from avoidctl.records.run_files import existing_sidecar, sidecar_for
from avoidctl.records.study_trials import (
    END_FILE,
    Trial,
    TrialState,
    outside_design_all,
    participant_dir,
    read_json,
    trials,
)

CONSENT_FILE = "consent.json"
EXIT_STOPPED = 130
EXIT_NO_INPUT = 2  # the waits need a terminal: a usage error, as for any missing input


@dataclasses.dataclass
class Session:
    """One sitting with one participant. ``devices`` are the options as ``avoidctl run``
    takes them (ports, --sim, live view, ...); the study sets the rest per trial.
    ``unattended`` (``--yes``): no waits, and answers from ``answers`` or left empty;
    ``accept_changes``: continue a participant whose earlier trials ran under another
    design (recorded in each new trial's sidecar)."""

    loaded: LoadedStudy
    participant: str
    devices: RunOptions
    unattended: bool = False
    answers: Answers | None = None
    ask: Callable[[str], str] = input
    accept_changes: bool = False  # go on under a design changed since earlier trials
    sim_participant: SimParticipant | None = None  # marks each trial (--sim-participant)


class _Stopped(Exception):
    def __init__(self, code: int) -> None:
        self.code = code


def run_participant(session: Session) -> int:
    """Run what is left of the participant's trials, holding the participant's lock (one
    runner per participant); the exit status (that of the trial that stopped the session,
    or 130 when it was stopped between trials)."""
    data_dir, participant = session.loaded.data_dir, session.participant
    with participant_lock(data_dir, participant) as dead:
        if dead is not None:
            _say(
                f"taking over the lock of an earlier `study run` of {participant} (PID "
                f"{dead.pid}, started {dead.started_at}), which is no longer running"
            )
        known = spelled_otherwise(data_dir, participant)
        if known is not None:
            raise InputError(
                Problem(
                    f"{participant!r} is the study's {known} under another spelling (IDs that "
                    f"differ only in case or leading zeros are one participant): did you mean "
                    f"{known}?",
                    source=str(data_dir),
                    field="--participant",
                )
            )
        _check_design(session)
        return _stoppable(session)


def _check_design(session: Session) -> None:
    """Refuse to go on with a participant part way under a design that has changed since
    their earlier trials, unless told to: one participant's data under two designs is a
    decision for the experimenter, not a default."""
    loaded = session.loaded
    changed = [
        f"trial {trial.position} ({attempt.log.name}): {why}"
        for trial, attempt, why in outside_design_all(loaded, session.participant)
    ]
    if not changed:
        return
    if session.accept_changes:
        _say(f"{session.participant}: going on under today's design (--accept-changes):")
        _say("\n".join(f"  {line}" for line in changed))
        return
    raise InputError(
        [
            Problem(
                f"{session.participant}'s earlier trials ran under another design than "
                "study.yaml's now; restore it, or give --accept-changes to go on under "
                "today's (the new trials record it)",
                source=loaded.doc.source,
            ),
            *(Problem(line) for line in changed),
        ]
    )


def _stoppable(session: Session) -> int:
    previous = signal.signal(signal.SIGTERM, _stop)
    try:
        return _session(session)
    except (KeyboardInterrupt, EOFError, _Stopped) as exc:
        code = exc.code if isinstance(exc, _Stopped) else EXIT_STOPPED
        if isinstance(exc, EOFError):  # not a stop: nobody is there to answer (exit 2)
            _say("\nstandard input is closed: nothing to wait on (--yes runs without waits)")
            code = EXIT_NO_INPUT
        _say(f"\nstopped; `avoidctl study run` again continues with {session.participant}")
        return code
    finally:
        signal.signal(signal.SIGTERM, previous)


def _stop(signum: int, _frame: FrameType | None) -> None:
    raise _Stopped(128 + signum)


def _session(session: Session) -> int:
    loaded, participant = session.loaded, session.participant
    sequence = trials(loaded, participant)
    folder = participant_dir(loaded, participant)
    left = [t for t in sequence if t.state is not TrialState.done]
    if not any(t.attempts for t in sequence):
        _brief(session, folder)
    by_name = {c.name: c for c in loaded.study.conditions}
    planned = sum(t.planned is not None for t in sequence)
    for trial in left:
        if trial.state is TrialState.unanswered:
            ran = next(a for a in trial.attempts if a.complete)
            _say(f"trial {trial.position} ({ran.condition}) ran to its end: its questions")
            _amend(ran.log, answers=_questionnaire(session, ran.condition))
            continue
        if trial.planned is None:  # a place today's design no longer has: nothing to run
            continue
        condition = by_name[trial.planned]
        code, recorded = _trial(session, trial, condition, planned, folder)
        if code != 0:
            kept = (
                "it is kept, marked incomplete, and redone"
                if recorded
                else "it stopped before its first frame: nothing was recorded, and it runs"
            )
            _say(
                f"trial {trial.position} ({condition.name}) did not run to its end (exit "
                f"{code}); {kept} when you continue"
            )
            return code
    end = folder / END_FILE
    if loaded.study.questionnaire.at_end and not end.exists():
        _say("the last trial is done: the final questions")
        items = loaded.study.questionnaire.at_end
        given = session.answers.at_end if session.answers else {}
        _create_json(end, {"participant": participant, "answers": _ask(session, items, given)})
    _say(f"{participant}: all {planned} trials done")
    return 0


def _brief(session: Session, folder: Path) -> None:
    """Before the first trial: the briefing, and the consent the experimenter confirms."""
    study = session.loaded.study
    folder.mkdir(parents=True, exist_ok=True)
    if study.briefing:
        _say(f"Briefing (read it to the participant):\n{study.briefing.rstrip()}")
        _wait(session, "press Enter when the participant has been briefed")
    if study.consent and not (folder / CONSENT_FILE).exists():
        _say(f"Consent: {study.consent}")
        if not session.unattended and session.ask("confirmed? [y/N] ").strip().lower() != "y":
            raise InputError("consent not confirmed: no trial was run")
        by = "--yes" if session.unattended else "the experimenter"
        _create_json(folder / CONSENT_FILE, {"consent": study.consent, "confirmed_by": by})


def _trial(
    session: Session, trial: Trial, condition: Condition, total: int, folder: Path
) -> tuple[int, bool]:
    """Run the trial: its exit status, and whether it recorded a frame (its files kept)."""
    loaded = session.loaded
    study = loaded.study
    settings = ", ".join(f"{k} {v}" for k, v in condition.settings().items()) or "the profile's"
    who = session.participant
    _say(f"trial {trial.position} of {total} for {who}: {condition.name} ({settings})")
    _wait(session, "press Enter to start the trial (Ctrl-C stops the session)")
    pipeline = loaded.pipeline(condition)
    log = trial.next_log(folder)
    block = {
        "title": study.title,
        "participant": session.participant,
        "position": trial.position,
        "condition": condition.name,
        "settings": condition.settings(),
        "attempt": len(trial.attempts) + 1,
        "counterbalance": study.counterbalance,
        "seed": study.seed,
        "order": [c.name for c in loaded.sequence(session.participant)],
        "design": loaded.design(),
    }
    if session.accept_changes:
        block["accepted_changes"] = True
    options = dataclasses.replace(
        session.devices,
        log=log,
        duration_s=study.trial.duration_s,
        ends=trial_end(study.trial),
        audience=session.devices.audience if condition.audience is None else condition.audience,
        overrides=[*study.set, *condition.overrides()],
        sidecar={"study": block},
    )
    code = run(pipeline, options)
    if not log.exists():  # it ended before its first frame: nothing to keep
        return code, False
    _amend(log, complete=code == 0)
    if code == 0 and session.sim_participant is not None:
        seed = f"{session.participant}/{trial.position}/{block['attempt']}"
        mark = session.sim_participant.mark(log, pipeline.relationship, seed)
        record = session.sim_participant.as_record(seed)
        _amend(log, marks=[] if mark is None else [mark], sim_participant=record)
    if code == 0:
        _amend(log, answers=_questionnaire(session, condition.name))
    return code, True


def trial_end(end: TrialEnd) -> Callable[[float, Summary, bool], str | None]:
    """The trial's end before ``duration_s``, checked by the loop at each frame."""

    def ends(time_s: float, summary: Summary, key: bool) -> str | None:
        if key and end.end_key:
            return END_KEY_REASON
        first = summary.avoidances[0].time_s if summary.avoidances else None
        if end.settle_s is not None and first is not None and time_s >= first + end.settle_s:
            return SETTLED_REASON.format(end.settle_s)
        return None

    return ends


def _questionnaire(session: Session, condition: str) -> dict[str, Any]:
    given = session.answers.for_condition(condition) if session.answers else {}
    return _ask(session, session.loaded.study.questionnaire.after_trial, given)


def _ask(session: Session, items: list[Item], given: dict[str, Any]) -> dict[str, Any]:
    """Each item's answer: from ``given``, empty when unattended, else typed in (an empty
    line leaves it unanswered; an answer that does not fit is asked again)."""
    if session.unattended or session.answers is not None:
        return {item.id: given.get(item.id) for item in items}
    out: dict[str, Any] = {}
    for item in items:
        if item.kind == "likert":
            low, high = item.anchors or ("", "")
            prompt = f"{item.text} [{item.id}]: 1 = {low} ... {item.points} = {high}: "
        else:
            prompt = f"{item.text} [{item.id}]: "
        while True:
            text = session.ask(prompt).strip()
            value = _parse(item, text)
            why = item.check(value)
            if why is None:
                out[item.id] = value
                break
            _say(f"  {why}")
    return out


def _parse(item: Item, text: str) -> Any:
    if not text:
        return None
    if item.kind == "text":
        return text
    try:
        number = float(text)
    except ValueError:
        return text  # item.check says what was expected
    return int(number) if number.is_integer() else number


def _wait(session: Session, prompt: str) -> None:
    if not session.unattended:
        session.ask(f"{prompt} ")


def _say(text: str) -> None:
    print(text, flush=True)


def _amend(log: Path, marks: list[dict[str, Any]] | None = None, **fields: Any) -> None:
    """Set fields of the trial's ``study`` block in its sidecar (and add ``marks`` to the
    run's own), replaced whole."""
    sidecar = existing_sidecar(log) or sidecar_for(log)
    data = read_json(sidecar)
    data["study"] = {**data.get("study", {}), **fields}
    if marks:
        data["marks"] = [*data.get("marks", []), *marks]
    with _replacing(sidecar) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n", encoding="utf-8")


@contextlib.contextmanager
def _replacing(path: Path) -> Iterator[Path]:
    tmp = path.with_name(path.name + ".tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _create_json(path: Path, data: dict[str, Any]) -> None:
    """A new record, never over one already there."""
    data = {**data, "at": datetime.now(UTC).isoformat()}
    with open(path, "x", encoding="utf-8") as handle:
        json.dump(data, handle, indent=2)
        handle.write("\n")
