"""`avoidctl sweep`: replay logs under every combination of some profile values, one row
per combination and log, as CSV, JSON or a heatmap."""

import itertools
import json
import sys
from collections.abc import Iterator
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, TextIO

import typer

from avoidctl.cli.options import (
    DomOpt,
    JsonOpt,
    ProfileOpt,
    SchedulerOpt,
    SetOpt,
    WorkersOpt,
    choice_option,
    load_setup,
    note,
    relationship_option,
    usage_error,
)
from avoidctl.step.names import RelationshipChoice

SWEEP_TASKS = ("avoidctl.analysis.sweep.simulate",)  # what a pool's fork server imports


class Metric(StrEnum):
    """The figures of a sweep's row (those of replay --json), one of which a heatmap shows."""

    first_avoid_frame = "first_avoid_frame"
    avoid_count = "avoid_count"
    mean_intensity = "mean_intensity"
    endurance_share = "endurance_share"


def sweep(
    logs: Annotated[
        list[Path], typer.Argument(metavar="LOG", help="One or more distance logs (CSV).")
    ],
    param: Annotated[
        list[str],
        typer.Option(
            "--param",
            metavar="KEY=RANGE",
            help=(
                "KEY=START:STOP:STEP (STOP included when a step lands on it), or KEY=A,B,C; "
                "keys as in --set: decay, friend.tolerance, friend.b, ...; closeness sweeps "
                "the relationship itself, e.g. closeness=0:1:0.05 (repeatable)."
            ),
        ),
    ],
    relationship: Annotated[
        RelationshipChoice | None,
        relationship_option(
            "--relationship",
            "-r",
            help="Who approaches: a name or a closeness in [0, 1] (required, unless "
            "--param closeness=... sweeps it).",
        ),
    ] = None,
    profile: ProfileOpt = "default",
    dominance: DomOpt = None,
    set_: SetOpt = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write the results CSV here (default: stdout)."),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(help="A heatmap of --metric for two parameters (PNG, SVG or PDF)."),
    ] = None,
    metric: Annotated[
        Metric, choice_option(Metric, "--metric", help="What the heatmap shows.")
    ] = Metric.first_avoid_frame,
    memory_budget: Annotated[
        float,
        typer.Option(
            "--memory-budget",
            metavar="MB",
            min=64,
            help="Memory for the combinations' work, in MB: they are computed in chunks "
            "that fit it.",
        ),
    ] = 1024,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Replay logs under every combination of some profile values, fast (vectorized), one
    row per combination and log: the values, first_avoid_frame, avoid_count,
    mean_intensity, endurance_share — exactly what replay --set ... --json reports.

    Every combination is checked before any is computed. Rows are written as each log is
    done; a progress bar with the time left shows on a terminal (not with --json). The
    combinations x logs are split among --workers processes, or a Dask cluster's workers
    (--scheduler); the memory budget is for them all.
    """
    from avoidctl.analysis.sweep.workers import open_workers, start_early

    start_early(workers, scheduler, SWEEP_TASKS)
    from avoidctl.analysis.sweep.budget import budgeted
    from avoidctl.analysis.sweep.grid import (
        CLOSENESS_KEY,
        build_grid,
        count_combinations,
        parse_param,
    )
    from avoidctl.analysis.sweep.simulate import estimated_frames, run_sweep
    from avoidctl.records.distance_log import read_distance_log

    params = [parse_param(spec) for spec in param]
    keys = [p.key for p in params]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise usage_error(f"--param {', '.join(twice)} is given more than once: give each key once")
    if CLOSENESS_KEY in keys and relationship is not None:
        raise usage_error(
            f"--param {CLOSENESS_KEY} sweeps the relationship: leave out --relationship"
        )
    if CLOSENESS_KEY not in keys and relationship is None:
        raise usage_error(
            "give --relationship (a name or a closeness), or sweep it with --param "
            f"{CLOSENESS_KEY}=START:STOP:STEP"
        )
    if out is not None:
        from avoidctl.errors import check_output_path
        from avoidctl.records.run_files import read_files

        check_output_path(out, "--out", inputs=read_files(logs, {"the profile": profile}))
    if plot is not None:
        from avoidctl.analysis.figures.output import check_output

        check_output(plot, "--plot")
        if len(params) != 2:
            raise usage_error("--plot draws a heatmap of two parameters: give exactly two --param")
    count = count_combinations(params)
    with open_workers(workers, scheduler, SWEEP_TASKS, note) as pool:
        budgeted(pool, count, memory_budget)  # before the grid is built
        setup = load_setup(profile, set_)
        distance_logs = [read_distance_log(path) for path in logs]
        for distance_log in distance_logs:
            if distance_log.note is not None:
                note(distance_log.note)
        from rich.console import Console
        from rich.progress import Progress

        shown = not as_json and sys.stderr.isatty()
        # on stderr, and stdout left alone: it may be the rows, piped on
        bar = Progress(
            console=Console(stderr=True), transient=True, disable=not shown, redirect_stdout=False
        )
        with bar:
            checking = bar.add_task("checking combinations", total=count)
            grid = build_grid(
                setup, params, relationship, dominance, lambda n: bar.advance(checking, n)
            )
            bar.remove_task(checking)
            # a pass over each log's bytes, for the bar's total only: not when there is no bar
            total = count * sum(estimated_frames(path) for path in logs) if shown else None
            sweeping = bar.add_task(f"sweeping {count:,} combinations", total=total)
            rows = run_sweep(
                grid, distance_logs, memory_budget, lambda n: bar.advance(sweeping, n), pool
            )
            if plot is not None:
                from avoidctl.analysis.figures.heatmap import save_heatmap

                kept = list(rows)
                save_heatmap(plot, kept, params[0].key, params[1].key, metric.value)
                print(f"figure written to {plot}", file=sys.stderr)  # stdout may be the rows
                rows = iter(kept)
            if as_json:
                _write_json(rows, keys)
            else:
                _write_rows(rows, out)


def _write_json(rows: Iterator[dict[str, Any]], keys: list[str]) -> None:
    """One JSON array, written row by row: the swept values as the numbers they are (the
    CSV prints them as given)."""
    sys.stdout.write("[")
    for i, row in enumerate(rows):
        sys.stdout.write(
            (", " if i else "") + json.dumps({**row, **{k: float(row[k]) for k in keys}})
        )
    sys.stdout.write("]\n")


def _write_rows(rows: Iterator[dict[str, Any]], out: Path | None) -> None:
    """The rows as CSV, to ``out`` (as NAME.partial until the last row is written, so a
    sweep that fails leaves no file that passes for a whole one) or to stdout."""
    import io

    from avoidctl.records.frame_log import whole_output

    first = next(rows, None)
    if first is None:
        return
    if out is None:
        _csv_rows(itertools.chain([first], rows), list(first), sys.stdout)
        return
    with whole_output(out) as handle, io.TextIOWrapper(handle, "utf-8", newline="") as text:
        count = _csv_rows(itertools.chain([first], rows), list(first), text)
    print(f"wrote {count} rows to {out}", file=sys.stderr)


def _csv_rows(rows: Iterator[dict[str, Any]], names: list[str], handle: TextIO) -> int:
    """The rows under ``names`` (floats as repr, None as empty); how many."""
    import csv

    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(names)
    count = 0
    for row in rows:
        writer.writerow([_cell(row[name]) for name in names])
        count += 1
    return count


def _cell(value: Any) -> Any:
    return "" if value is None else repr(value) if isinstance(value, float) else value
