"""`avoidctl study`: a user study end to end: the study file, the plan of who meets which
condition when, the trials (through `avoidctl run`'s own loop), their status and one
tidy export."""

import inspect
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.options import (
    JsonOpt,
    ProfileOpt,
    note,
    split_audience,
    usage_error,
    validate_each,
)
from avoidctl.cli.run import run as run_command

if TYPE_CHECKING:
    from avoidctl.config.study import LoadedStudy
    from avoidctl.live.sim_participant import SimParticipant

study_app = typer.Typer(
    help="Run a user study: conditions, counterbalancing, trials, questionnaires, export.",
    no_args_is_help=True,
)

StudyArg = Annotated[
    Path, typer.Argument(metavar="NAME", help="The study's folder (or its study.yaml).")
]
# `study run` takes every option of `avoidctl run` but these, which the study sets
STUDY_SETS = ("profile", "relationship", "dominance", "set_", "duration", "log")


def _with_run_options(func: Callable[..., None]) -> Callable[..., None]:
    """Give ``func`` (which takes them as ``**devices``) the device options of `avoidctl
    run`, as that command declares them: one definition, so the two never drift apart."""
    own = inspect.signature(func, eval_str=True)
    theirs = inspect.signature(run_command, eval_str=True).parameters.values()
    params = [p for p in own.parameters.values() if p.kind is not p.VAR_KEYWORD]
    params += [p for p in theirs if p.name not in STUDY_SETS]
    func.__signature__ = own.replace(parameters=params)  # type: ignore[attr-defined]
    return func


@study_app.command("new", short_help="Write a study folder that runs as it is.")
def study_new(name: StudyArg, profile: ProfileOpt = "default") -> None:
    """Write NAME/study.yaml (commented: the paper's four worked examples as conditions, a
    Latin square, Godspeed items), its JSON Schema, and a copy of the profile."""
    from avoidctl.config.study import new_study

    path = new_study(name, profile)
    print(f"wrote {path}; next: avoidctl study plan {name} --participants 4")


@study_app.command("validate", short_help="Check study files, each problem with its line.")
def study_validate(
    names: Annotated[list[Path], typer.Argument(metavar="NAME", help="Study folders or files.")],
) -> None:
    """Check study files and build every condition's pipeline (exit 2 if any fails). A
    condition's audience that its profile ignores (expression off) is noted, and so is
    every trial that ran under another design than the file's now."""
    from avoidctl.config.study import load_study

    def check(name: Path) -> None:
        loaded = load_study(name)
        _note_idle_audiences(loaded)
        _note_outside_design(loaded)

    validate_each(names, check)


@study_app.command("schema", short_help="Print the JSON Schema of study files.")
def study_schema() -> None:
    """Print the study JSON Schema (`study new` writes it beside study.yaml)."""
    from avoidctl.config.study import study_schema as schema

    print(json.dumps(schema(), indent=2))


@study_app.command("plan", short_help="Print each participant's order of conditions.")
def study_plan(
    name: StudyArg,
    participants: Annotated[
        int, typer.Option("--participants", "-n", min=1, max=999, help="How many.")
    ] = 4,
    as_json: JsonOpt = False,
) -> None:
    """Print each participant's order of conditions (P01, P02, ...), as `study run` will
    run them."""
    from avoidctl.config.counterbalance import participant_ids, williams_rows
    from avoidctl.config.study import load_study

    loaded = load_study(name, check_conditions=False)
    plan = {pid: [c.name for c in loaded.sequence(pid)] for pid in participant_ids(participants)}
    square = len(williams_rows(len(loaded.study.conditions)))
    if loaded.study.counterbalance == "latin_square" and participants % square:
        note(
            f"the balanced Latin square of {len(loaded.study.conditions)} "
            f"conditions has {square} rows; with {participants} participants some rows are "
            f"used more often than others: a multiple of {square} keeps it balanced"
        )
    if as_json:
        rows = [{"id": pid, "order": order} for pid, order in plan.items()]
        print(json.dumps({"participants": rows}))
        return
    # plain columns, as wide as their names: a terminal too narrow wraps rather than cuts
    length = len(next(iter(plan.values())))
    lines = [["participant", *(str(i) for i in range(1, length + 1))]]
    lines += [[pid, *order] for pid, order in plan.items()]
    widths = [max(len(line[i]) for line in lines) for i in range(length + 1)]
    for line in lines:
        print(
            "  ".join(cell.ljust(width) for cell, width in zip(line, widths, strict=True)).rstrip()
        )


@study_app.command("run", short_help="Run one participant's trials.")
@_with_run_options
def study_run(
    name: StudyArg,
    participant: Annotated[
        str | None, typer.Option("--participant", "-P", metavar="ID", help="e.g. P03.")
    ] = None,
    participants: Annotated[
        str | None,
        typer.Option(
            "--participants",
            metavar="FIRST-LAST",
            help="Several participants in turn, e.g. P01-P04 (instead of --participant).",
        ),
    ] = None,
    yes: Annotated[
        bool,
        typer.Option("--yes", help="No waits, consent taken as confirmed, answers left empty."),
    ] = False,
    answers: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="Questionnaire answers from a YAML or JSON file."),
    ] = None,
    sim_participant: Annotated[
        str | None,
        typer.Option(
            "--sim-participant",
            metavar="KEY=V,...",
            help="With --sim: a simulated participant marks each trial where a robot with "
            "these constants would first avoid (keys as --set; a relationship's key is the "
            "trial's own), plus reaction_s and a normal noise_s, seeded and recorded; e.g. "
            "tolerance=0.9,reaction_s=0.3,noise_s=0.05.",
        ),
    ] = None,
    accept_changes: Annotated[
        bool,
        typer.Option(
            "--accept-changes",
            help="Go on with a participant whose earlier trials ran under another design "
            "(study.yaml's conditions or order changed since); each new trial records it.",
        ),
    ] = False,
    **devices: Any,
) -> None:
    """Run what is left of one participant's trials, each through `avoidctl run`'s loop
    (the same device options), then its questionnaire; resumable.

    Before each trial it shows the condition and waits for Enter. During a trial: space
    marks a moment, n types a note, 0-9 set the audience, e ends the trial. Each trial
    writes NAME/data/ID/<position>-<condition>.csv and its sidecar. Run it again to
    continue: an interrupted trial is kept, marked incomplete, and redone as -2, -3.
    Exit status: 0 when every trial is done; else that of the trial that stopped (as
    `avoidctl run`'s), or 130 when stopped between trials.
    """
    from avoidctl.config.study import load_answers, load_study
    from avoidctl.live.setup import RunOptions
    from avoidctl.live.study_run import Session, run_participant

    ids = _participant_ids(participant, participants)
    if devices["sim"] and (devices["sensor"] is not None or devices["arm"] is not None):
        raise usage_error(
            "--sim brings its own virtual sensor and arm: leave out --sensor and --arm"
        )
    loaded = load_study(name)
    _note_idle_audiences(loaded)
    simulated = _sim_participant(loaded, sim_participant, devices["sim"])
    given = load_answers(answers, loaded.study) if answers is not None else None
    # an option not given (None) is RunOptions' default, as `avoidctl run` has it
    devices["audience"], devices["audience_topic"] = split_audience(devices["audience"])
    options = RunOptions(**{key: value for key, value in devices.items() if value is not None})
    for one in ids:
        session = Session(
            loaded,
            one,
            options,
            unattended=yes,
            answers=given,
            accept_changes=accept_changes,
            sim_participant=simulated,
        )
        code = run_participant(session)
        if code != 0:
            raise typer.Exit(code)


MAX_ID = 64  # a participant code, one folder name: never a file name too long
MAX_PARTICIPANTS = 1000


def _participant_ids(one: str | None, several: str | None) -> list[str]:
    """--participant ID, or --participants FIRST-LAST (P01-P04: P01, P02, P03, P04)."""
    import re

    from avoidctl.config.study import NAME_PATTERN

    if (one is None) == (several is None):
        raise usage_error("give --participant ID, or --participants FIRST-LAST (one of the two)")
    if one is not None:
        ids = [one]
    else:
        assert several is not None
        found = re.fullmatch(r"(\D{0,60})(\d{1,9})-(\D{0,60})(\d{1,9})", several)
        if found is None or found[1] != found[3] or int(found[2]) > int(found[4]):
            raise usage_error(
                f"--participants {several[:80]!r}: expected FIRST-LAST with one prefix, "
                "e.g. P01-P04"
            )
        if int(found[4]) - int(found[2]) >= MAX_PARTICIPANTS:
            raise usage_error(f"--participants: at most {MAX_PARTICIPANTS} in one go")
        width = len(found[2])
        ids = [f"{found[1]}{n:0{width}d}" for n in range(int(found[2]), int(found[4]) + 1)]
    for pid in ids:
        if not re.fullmatch(NAME_PATTERN, pid) or len(pid) > MAX_ID:
            raise usage_error(
                f"--participant {pid[:80]!r}: use 1-{MAX_ID} letters, digits, '-', '_', '.'"
            )
    return ids


def _sim_participant(loaded: "LoadedStudy", spec: str | None, sim: bool) -> "SimParticipant | None":
    """--sim-participant, checked against every condition before any trial runs."""
    if spec is None:
        return None
    if not sim:
        raise usage_error("--sim-participant marks trials on the virtual devices: add --sim")
    from avoidctl.config.pipeline import load
    from avoidctl.live.sim_participant import SimParticipant

    simulated = SimParticipant.parse(spec)
    for condition in loaded.study.conditions:
        relationship = loaded.pipeline(condition).relationship
        overrides = [*loaded.study.set, *condition.overrides(), *simulated.overrides(relationship)]
        load(loaded.profile_ref(), overrides)
    return simulated


@study_app.command("status", short_help="A table of participants x trials.")
def study_status(name: StudyArg, as_json: JsonOpt = False) -> None:
    """Each participant's trials: done, unanswered (ran; questions to ask), incomplete (to
    redo), to do."""
    from avoidctl.config.study import load_study
    from avoidctl.records.study_trials import participants, trials

    loaded = load_study(name, check_conditions=False)
    _note_outside_design(loaded)
    table = {p: [t.state.value for t in trials(loaded, p)] for p in participants(loaded)}
    if as_json:
        print(json.dumps({"participants": [{"id": p, "trials": s} for p, s in table.items()]}))
        return
    if not table:
        print(f"no participant yet: avoidctl study run {name} --participant P01")
        return
    from rich.table import Table

    from avoidctl.cli.options import console

    places = max(len(states) for states in table.values())
    out = Table("participant", *(str(i) for i in range(1, places + 1)))
    for participant, states in table.items():
        out.add_row(participant, *states, *([""] * (places - len(states))))
    console().print(out)


@study_app.command("export", short_help="One row per trial: settings, figures, answers.")
def study_export(
    name: StudyArg,
    out: Annotated[
        Path, typer.Option("--out", "-o", help="The CSV to write (its codebook beside it).")
    ] = Path("trials.csv"),
    events: Annotated[
        Path | None,
        typer.Option(
            help="Also one row per event (marks, notes, audience changes, avoidances, "
            "trial ends) with its frame and time, as CSV (its codebook beside it)."
        ),
    ] = None,
    frames: Annotated[
        Path | None,
        typer.Option(help="Also every frame of every trial: .csv, or .parquet (the study extra)."),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(help="Draw first avoidance and ratings by condition (PNG/SVG/PDF)."),
    ] = None,
) -> None:
    """Write one row per trial attempt: participant, position, condition, its settings
    (every --set key with the value it ran with), the figures `replay --json` gives for
    its log, marks, answers, and the log's path; and beside it TABLE.codebook.json and
    TABLE.codebook.md: each column's meaning, unit and type, the items and the codes."""
    from avoidctl.analysis.study import codebook
    from avoidctl.analysis.study import export as export
    from avoidctl.analysis.study import frames as study_frames
    from avoidctl.config.study import load_study, study_file
    from avoidctl.config.study_codebook import EVENT_COLUMNS

    loaded = load_study(name, check_conditions=False)
    study_files = {study_file(name): "the study file"} | {
        path: f"a trial's file ({path.relative_to(loaded.folder)})"
        for path in loaded.data_dir.rglob("*")
        if path.is_file()
    }
    tables = [(out, "--out"), *([(events, "--events")] if events is not None else [])]
    outputs = [
        (path, option + what)
        for table, option in tables
        for path, what in zip(
            (table, *codebook.codebook_paths(table)), ("", *[" (its codebook)"] * 2), strict=True
        )
    ]
    if frames is not None:
        study_frames.check_frames(frames)
        outputs.append((frames, "--frames"))
    if plot is not None:
        from avoidctl.analysis.figures.output import check_output

        check_output(plot, "--plot")
        outputs.append((plot, "--plot"))
    _check_outputs(outputs, study_files)
    found = export.rows(loaded)
    for line in found.notes:
        print(f"avoidctl: {line}", file=sys.stderr)
    columns = codebook.trial_columns(loaded, found)
    export.write_csv(loaded, columns, found.trials, out)
    paths = codebook.write_codebook(codebook.codebook(loaded, out, columns, events=False), out)
    print(f"wrote {out}: {len(found.trials)} trials (codebook {paths[0]}, {paths[1]})")
    if events is not None:
        export.write_csv(loaded, list(EVENT_COLUMNS), found.events, events)
        book = codebook.codebook(loaded, events, list(EVENT_COLUMNS), events=True)
        paths = codebook.write_codebook(book, events)
        print(f"wrote {events}: {len(found.events)} events (codebook {paths[0]}, {paths[1]})")
    if frames is not None:
        study_frames.write_frames(loaded, found.trials, frames)
        print(f"wrote {frames}")
    if plot is not None:
        from avoidctl.analysis.figures.output import save

        save(export.figure(loaded, found.trials), plot)
        print(f"wrote {plot}")


def _check_outputs(outputs: list[tuple[Path, str]], inputs: dict[Path, str]) -> None:
    """Each file the export writes (with the option it is written for) is none of its
    inputs, and none of the others it writes (``--events`` over ``--out``'s codebook)."""
    from avoidctl.errors import check_output_path

    for i, (path, option) in enumerate(outputs):
        earlier = {other: f"the file of {whose}" for other, whose in outputs[:i]}
        check_output_path(path, option, inputs={**inputs, **earlier})


def _note_outside_design(loaded: "LoadedStudy") -> None:
    """Say which trials ran under another design than study.yaml's now: each keeps what it
    ran as, and the experimenter should know the data holds two designs."""
    from avoidctl.records.study_trials import outside_design_all

    for _, attempt, why in outside_design_all(loaded):
        note(f"{attempt.log}: outside today's design: {why}")


def _note_idle_audiences(loaded: "LoadedStudy") -> None:
    """Say which conditions set an audience their profile ignores (easy to miss)."""
    for idle in loaded.idle_audiences():
        note(str(idle))
