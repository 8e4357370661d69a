"""`avoidctl fit`: the profile values that make the model avoid when people wanted it to,
from a trials table, with bootstrap intervals, per participant if asked, as text or JSON,
a figure, or written into a profile."""

import csv
import json
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.options import (
    JsonOpt,
    SchedulerOpt,
    SetOpt,
    WorkersOpt,
    choice_option,
    load_setup,
    note,
    profile_option,
    usage_error,
)
from avoidctl.step.names import RelationshipName

if TYPE_CHECKING:
    from avoidctl.analysis.fit.search import Fit
    from avoidctl.analysis.fit.trials import Trial
    from avoidctl.config.pipeline import Setup

# what a pool's fork server imports: the grid's sweep and the searches (pooling has both),
# and what a local search imports when it starts
FIT_TASKS = ("avoidctl.analysis.fit.pooling", "scipy.optimize")


class Unmarked(StrEnum):
    leave_out = "leave-out"
    no_avoid = "no-avoid"


def fit(
    params: Annotated[
        str,
        typer.Option(
            "--params",
            metavar="KEY,KEY",
            help="The profile keys to fit, comma-separated, as in --set: tolerance, decay, "
            "a, b, personal_space_cm, approach_gain, ... (a relationship's key is the fitted "
            "relationship's own).",
        ),
    ],
    trials: Annotated[
        Path | None,
        typer.Argument(
            metavar="TRIALS.csv",
            help="The trials table: columns log, observed_avoid_s (empty: no avoidance "
            "wanted), optional participant and relationship; or the table study export "
            "writes, read as it is.",
        ),
    ] = None,
    bounds: Annotated[
        list[str] | None,
        typer.Option(
            "--bounds",
            metavar="KEY=LO:HI",
            help="Limits of a fitted key (repeatable); default: a quarter to four times the "
            "profile's value, within what the profile accepts.",
        ),
    ] = None,
    relationship: Annotated[
        RelationshipName | None,
        choice_option(
            RelationshipName,
            "--relationship",
            "-r",
            help="The relationship fitted: the rows naming it or none (default: the one the "
            "rows name, else the profile's own).",
        ),
    ] = None,
    study: Annotated[
        Path | None,
        typer.Option(
            "--study",
            metavar="NAME",
            help="Instead of a table: a study's complete trials, each observed at its mark.",
        ),
    ] = None,
    observed: Annotated[
        str,
        typer.Option(
            "--observed",
            metavar="first_mark|mark:K|COLUMN",
            help="With --study or a study export: when the person wanted the avoidance, a "
            "trial's first mark, its K-th, or (an export) a column of times.",
        ),
    ] = "first_mark",
    unmarked: Annotated[
        Unmarked,
        choice_option(
            Unmarked,
            "--unmarked",
            help="With --study or a study export: a trial without that observation is left "
            "out (said), or one where no avoidance was wanted (no-avoid).",
        ),
    ] = Unmarked.leave_out,
    profile: Annotated[
        str | None,
        profile_option(
            "Profile name or YAML path (default: the study's, else default); the fitted keys "
            "start from its values."
        ),
    ] = None,
    set_: SetOpt = None,
    check: Annotated[
        list[str] | None,
        typer.Option(
            "--check",
            metavar="KEY=V,KEY=V",
            help="A point to score beside the fit (repeatable), a value for each --params "
            "key: its loss is printed beside the fit's; one better than the grid's best "
            "starts a local search, and one better than the fit's answer is taken (said).",
        ),
    ] = None,
    miss_penalty: Annotated[
        float,
        typer.Option(
            "--miss-penalty",
            metavar="SECONDS",
            min=0,
            help="What an avoidance where none was wanted, or none where one was, costs: as "
            "much as a time this far off.",
        ),
    ] = 3.0,
    reaction: Annotated[
        float,
        typer.Option(
            "--reaction",
            metavar="SECONDS",
            min=0,
            max=5,
            help="The participants' reaction time, measured apart: a mark is taken to come "
            "this long after the moment it marks (the model's first avoidance + this).",
        ),
    ] = 0.0,
    bootstrap: Annotated[
        int,
        typer.Option(
            "--bootstrap", metavar="N", min=20, help="Bootstrap samples for the 95 % intervals."
        ),
    ] = 200,
    seed: Annotated[int, typer.Option("--seed", metavar="N", help="Seed of the bootstrap.")] = 0,
    grid: Annotated[
        int,
        typer.Option(
            "--grid", metavar="N", min=27, max=250_000, help="Points of the coarse global grid."
        ),
    ] = 4096,
    per_participant: Annotated[
        bool,
        typer.Option(
            "--per-participant",
            help="Also fit each participant, partially pooled toward the group.",
        ),
    ] = False,
    plot: Annotated[
        Path | None,
        typer.Option(
            help="Observed against predicted times, and the loss over the two keys that "
            "matter most (PNG, SVG or PDF)."
        ),
    ] = None,
    write: Annotated[
        str | None,
        typer.Option(
            "--write",
            metavar="PROFILE",
            help="Write the group's fitted values into this profile (not a shipped one), "
            "comments kept; a value the data do not determine only with --force.",
        ),
    ] = None,
    force: Annotated[
        bool,
        typer.Option("--force", help="With --write: write values not determined too."),
    ] = False,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Fit profile values to people's trials: the model's first avoidance (plus
    --reaction) against the observed time of each, a coarse vectorized grid then a local
    search, a bootstrap over participants (over trials without participant ids) for 95 %
    intervals, and the fitted keys' correlations. A progress bar shows on a terminal (not
    with --json). The grids' sweeps, the local searches and the participants' fits are
    split among --workers processes, or a Dask cluster's workers (--scheduler), with the
    same result.

    A study's trials (--study, or the table `study export` writes) replay as they ran;
    each is observed at --observed, and one without that observation is left out and
    said (unless --unmarked no-avoid)."""
    from avoidctl.errors import require_extra

    require_extra("fit", "avoidctl fit")  # before any file is read
    from avoidctl.analysis.sweep.workers import open_workers, start_early

    start_early(workers, scheduler, FIT_TASKS)
    from avoidctl.analysis.fit.pooling import fit_participants, participants_of
    from avoidctl.analysis.fit.search import as_json as fit_json
    from avoidctl.analysis.fit.search import fit_group
    from avoidctl.analysis.fit.space import axes_of, parse_bounds, parse_checks
    from avoidctl.analysis.fit.table import FitTask
    from avoidctl.analysis.fit.trials import select

    if (trials is None) == (study is None):
        raise usage_error("give a trials table, or --study NAME (one of the two)")
    keys = [k.strip() for k in params.split(",") if k.strip()]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if not keys or twice:
        raise usage_error(f"--params {params}: give each key once, comma-separated")
    limits = parse_bounds(bounds or [])
    if plot is not None:
        from avoidctl.analysis.figures.output import check_output

        check_output(plot, "--plot")
    target = _writable(write) if write is not None else None
    source, given, profile_ref = _trials(trials, study, observed, unmarked)
    setup = load_setup(profile or profile_ref, set_)
    rel, kept = select(given, relationship, setup.loaded.profile.relationship, source)
    if all(trial.observed_s is None for trial in kept):
        print(
            "avoidctl: warning: no trial has an observed avoidance (a mark, or an "
            "observed_avoid_s): the fit can only find values with which the robot never "
            "avoids, and any such value fits as well",
            file=sys.stderr,
        )
    if per_participant:
        participants_of(kept)  # every trial names its participant, before any work
    axes = axes_of(setup, keys, limits, rel)
    checks = parse_checks(check or [], axes)
    task = FitTask(setup, rel, axes, kept, miss_penalty, reaction)
    with (
        open_workers(workers, scheduler, FIT_TASKS, note) as pool,
        _progress(shown=not as_json and sys.stderr.isatty()) as progress,
    ):
        result = fit_group(task, grid, bootstrap, seed, progress, pool, checks)
        people = (
            fit_participants(result, bootstrap, seed, progress, pool) if per_participant else []
        )
    if plot is not None:
        from avoidctl.analysis.fit.figure import save_fit_figure

        save_fit_figure(plot, result, people)
        print(f"figure written to {plot}", file=sys.stderr)
    for axis, u in zip(task.axes, result.point, strict=True):
        if min(u, 1 - u) < 0.02:  # the best value is where the search had to stop
            bound = axis.lo if u < 0.5 else axis.hi
            print(
                f"avoidctl: warning: {axis.key} = {result.params[axis.key].value:.4g} is at its "
                f"bound {bound:.4g}: the data may want it beyond (widen --bounds "
                f"{axis.key}=LO:HI)",
                file=sys.stderr,
            )
    for pair in result.sure.correlations:
        warning = pair.warning()
        if warning is not None:
            print(f"avoidctl: warning: {warning}", file=sys.stderr)
    if target is not None:
        loose = {k: e.undetermined for k, e in result.params.items() if e.undetermined}
        if loose and not force:
            said = "; ".join(f"{key}: {why}" for key, why in loose.items())
            raise usage_error(
                f"--write {write}: not written, as the data do not determine {said}; "
                "--force writes it all the same"
            )
        _write(target, result, source)
    if as_json:
        print(json.dumps(fit_json(result, [p.as_json() for p in people])))
    else:
        from avoidctl.cli.fit_text import print_fit

        print_fit(result, people)


def _trials(
    table: Path | None, study: Path | None, observed: str, unmarked: "Unmarked"
) -> "tuple[str, list[Trial], str]":
    """(where the trials come from, the trials, the profile they default to); each trial
    left out of a study's is said, and how many."""
    from avoidctl.analysis.fit.study import Observed, export_trials, is_export, study_trials
    from avoidctl.records.csvfile import opened

    choice = Observed.parse(observed, unmarked.value)
    if study is None:
        from avoidctl.analysis.fit.trials import read_trials

        assert table is not None
        with opened(table) as handle:
            export = is_export(next(csv.reader(handle), []))
        if not export:
            return str(table), read_trials(table), "default"
        found, left_out = export_trials(table, choice)
        profile_ref = "default"
    else:
        loaded, found, left_out = study_trials(study, choice)
        profile_ref = loaded.profile_ref()
    for line in left_out:
        print(f"left out: {line}", file=sys.stderr)
    if left_out:
        print(f"left out {len(left_out)} trial(s); {len(found)} fitted", file=sys.stderr)
    return str(study or table), found, profile_ref


def _writable(name: str) -> "Setup":
    """The profile --write names, checked before any work: one that exists (said as
    --write's, with how to make it) and is not shipped with avoidctl."""
    from avoidctl.cli.calibrate import writable_profile
    from avoidctl.errors import InputError

    try:
        setup = load_setup(name, None)
    except InputError as exc:
        if not any(p.field == "--profile" for p in exc.problems):
            raise
        raise usage_error(
            f"--write {name}: no such profile; make one with `avoidctl profiles new {name}`"
        ) from None
    writable_profile(setup, "--write")
    return setup


def _write(target: "Setup", result: "Fit", trials: str) -> None:
    import datetime

    from avoidctl.analysis.fit.write import changes_for, write_fit

    values = {axis.override: result.params[axis.key].value for axis in result.task.axes}
    changes = changes_for(target.loaded.doc.data, values, result.task.relationship)
    keys = ", ".join(axis.key for axis in result.task.axes)
    when = datetime.date.today().isoformat()
    reaction = result.task.reaction_s
    late = f", marks less a reaction of {reaction:g} s" if reaction else ""
    comment = f"on {when}: {keys} from {trials} ({len(result.task.trials)} trials{late})"
    write_fit(target.loaded.path, changes, comment)
    print(f"written to {target.loaded.path}", file=sys.stderr)


class _progress:
    """A rich progress bar on stderr, one stage at a time (stdout may be the JSON)."""

    def __init__(self, shown: bool) -> None:
        from rich.console import Console
        from rich.progress import Progress

        self.bar = Progress(
            console=Console(stderr=True), transient=True, disable=not shown, redirect_stdout=False
        )
        self.task: Any = None

    def __enter__(self) -> Callable[[str, float | None], Callable[[float], None]]:
        self.bar.__enter__()
        return self.stage

    def __exit__(self, *exc: object) -> None:
        self.bar.__exit__(None, None, None)

    def stage(self, description: str, total: float | None) -> Callable[[float], None]:
        if self.task is not None:
            self.bar.remove_task(self.task)
        task = self.task = self.bar.add_task(description, total=total)
        return lambda n: self.bar.advance(task, n)
