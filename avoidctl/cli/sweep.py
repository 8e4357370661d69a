"""`avoidctl sweep`: replay logs under every combination of some profile values, one row
per combination and log, as CSV, JSON or a heatmap."""

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from avoidctl.cli.options import (
    DomOpt,
    JsonOpt,
    ProfileOpt,
    SetOpt,
    choice_option,
    load_setup,
    usage_error,
)
from avoidctl.step.names import RelationshipName


def sweep(
    logs: Annotated[
        list[Path], typer.Argument(metavar="LOG", help="One or more distance logs (CSV).")
    ],
    relationship: Annotated[
        RelationshipName,
        choice_option(RelationshipName, "--relationship", "-r", help="Who approaches (required)."),
    ],
    param: Annotated[
        list[str],
        typer.Option(
            "--param",
            metavar="KEY=RANGE",
            help=(
                "KEY=START:STOP:STEP (STOP included when a step lands on it), or KEY=A,B,C; "
                "keys as in --set: decay, friend.tolerance, friend.b, ... (repeatable)."
            ),
        ),
    ],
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
        str,
        typer.Option(
            help="What the heatmap shows: first_avoid_frame, avoid_count, mean_intensity "
            "or endurance_share."
        ),
    ] = "first_avoid_frame",
    as_json: JsonOpt = False,
) -> None:
    """Replay logs under every combination of some profile values, fast (vectorized), one
    row per combination and log: the values, first_avoid_frame, avoid_count,
    mean_intensity, endurance_share — exactly what replay --set ... --json reports."""
    from avoidctl.analysis.distance_log import read_distance_log
    from avoidctl.analysis.sweep import METRICS, parse_param, run_sweep

    params = [parse_param(spec) for spec in param]
    keys = [p.key for p in params]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise usage_error(f"--param {', '.join(twice)} is given more than once: give each key once")
    if out is not None:
        from avoidctl.errors import check_output_path

        for path in logs:
            check_output_path(out, "--out", not_same_as=path)
    if metric not in METRICS:
        raise usage_error(f"--metric must be one of {', '.join(METRICS)}")
    if plot is not None:
        from avoidctl.analysis.plots import check_output

        check_output(plot, "--plot")
        if len(params) != 2:
            raise usage_error("--plot draws a heatmap of two parameters: give exactly two --param")
    setup = load_setup(profile, set_)
    distance_logs = [read_distance_log(path) for path in logs]
    from rich.progress import Progress

    with Progress(transient=True, disable=not sys.stderr.isatty()) as bar:
        task = bar.add_task("sweeping", total=None)
        rows = run_sweep(
            setup,
            params,
            relationship,
            dominance,
            distance_logs,
            lambda done, total: bar.update(task, completed=done, total=total),
        )
    if plot is not None:
        from avoidctl.analysis.plots import save_heatmap

        save_heatmap(plot, rows, params[0].key, params[1].key, metric)
        print(f"figure written to {plot}", file=sys.stderr)  # stdout may be the rows
    if as_json:  # the swept values as the numbers they are (the CSV prints them as given)
        numbers = [{**row, **{k: float(row[k]) for k in keys}} for row in rows]
        print(json.dumps(numbers))
        return
    _write_rows(rows, out)


def _write_rows(rows: list[dict[str, Any]], out: Path | None) -> None:
    import csv

    if not rows:
        return
    handle = out.open("w", newline="", encoding="utf-8") if out is not None else sys.stdout
    try:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {
                    k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                    for k, v in row.items()
                }
            )
    finally:
        if out is not None:
            handle.close()
            print(f"wrote {len(rows)} rows to {out}", file=sys.stderr)
