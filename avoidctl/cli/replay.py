"""`avoidctl replay`: the live loop's step over a recorded log, under the run's own settings
or compared across relationships, Dominances or profiles."""

import json
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.options import (
    DomOpt,
    JsonOpt,
    RelOpt,
    SetOpt,
    build_pipeline,
    console,
    load_setup,
    usage_error,
)
from avoidctl.step.names import Dominance, RelationshipName

if TYPE_CHECKING:
    from avoidctl.config.pipeline import Pipeline


class CompareOpt(StrEnum):
    relationship = "relationship"
    dominance = "dominance"


def replay(
    log: Annotated[
        Path,
        typer.Argument(
            metavar="LOG",
            help="Distance log CSV: a header with distance_cm or distance_raw_cm, optional time_s.",
        ),
    ],
    profile: Annotated[
        str | None,
        typer.Option(
            "--profile",
            "-p",
            help="Profile name or YAML path; default: the run's own (from the log's sidecar "
            ".json), else default.",
        ),
    ] = None,
    relationship: RelOpt = None,
    dominance: DomOpt = None,
    set_: SetOpt = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write the frame CSV here.")
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            help="Draw the paper's Fig. 2 (or, with a comparison, the s traces) to PNG/SVG/PDF."
        ),
    ] = None,
    compare: Annotated[
        CompareOpt | None,
        typer.Option(help="Replay under every relationship, or every Dominance, and compare."),
    ] = None,
    compare_profiles: Annotated[
        str | None, typer.Option(help="Replay under each of these profiles (A,B,...) and compare.")
    ] = None,
    calibration: Annotated[
        Path | None,
        typer.Option(
            help="Apply this sensor calibration (from `avoidctl calibrate sensor`) to raw readings."
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Run the live loop's per-frame step over a recorded distance log, with no hardware.

    A run's log replays under the run's own settings: the profile, --set values,
    relationship and Dominance recorded in its sidecar .json are used for any of them not
    given here.
    """
    from avoidctl.analysis.distance_log import read_distance_log
    from avoidctl.errors import check_output_path

    if plot is not None:
        from avoidctl.analysis.plots import check_output

        check_output(plot, "--plot")
    if out is not None:
        check_output_path(out, "--out", not_same_as=log)
    distance_log = read_distance_log(log)
    if compare is not None or compare_profiles is not None:
        if out is not None:
            raise usage_error("--out writes one replay's frames; it does not go with a comparison")
        _compare(
            distance_log,
            profile or "default",
            relationship,
            dominance,
            set_,
            compare,
            compare_profiles,
            plot,
            as_json,
        )
        return
    from avoidctl.analysis.replay import replay as run_replay
    from avoidctl.analysis.replay import trace

    side = _run_settings(log)
    scale_offset = side.get("calibration", (1.0, 0.0))
    if side:
        profile = profile or side.get("profile")
        set_ = set_ if set_ is not None else side["overrides"]
        relationship = relationship or RelationshipName(side["relationship"])
        dominance = dominance or Dominance(side["dominance"])
    if calibration is not None:
        from avoidctl.config.calibration import load as load_calibration

        found = load_calibration(calibration)
        scale_offset = (found.scale, found.offset_cm)
    pipeline = build_pipeline(
        load_setup(profile or "default", set_), relationship, dominance, scale_offset
    )
    if plot is not None:
        from avoidctl.analysis.plots import dislike_figure, save

        summary, frames = trace(pipeline, distance_log, log.name)
        if out is not None:
            run_replay(pipeline, distance_log, out)
        title = (
            f"{log.name}: profile {pipeline.setup.loaded.profile.name}, "
            f"{pipeline.relationship.value}, Dominance {pipeline.dominance.value}"
        )
        save(dislike_figure(frames, title), plot)
    else:
        summary = run_replay(pipeline, distance_log, out)
    if as_json:
        head = {
            "profile": pipeline.setup.loaded.profile.name,
            "relationship": pipeline.relationship.value,
            "dominance": pipeline.dominance.value,
        }
        print(json.dumps({**head, **summary.as_json()}))
        return
    from avoidctl.analysis.display import print_summary

    print_summary(console(), pipeline, summary, log, out)
    if plot is not None:
        console().print(f"figure written to {plot}")


def _run_settings(log: Path) -> dict[str, Any]:
    """The settings a run recorded beside its log (profile path, overrides, relationship,
    Dominance), or {} when the log has no readable sidecar."""
    try:
        side = json.loads(log.with_suffix(".json").read_text(encoding="utf-8"))
        settings: dict[str, Any] = {
            "relationship": RelationshipName(side["relationship"]).value,
            "dominance": Dominance(side["dominance"]).value,
            "overrides": [str(x) for x in side.get("overrides", [])],
        }
        path = Path(side["profile"]["path"])
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    if path.is_file():
        settings["profile"] = str(path)
    recorded = side.get("calibration")
    if isinstance(recorded, dict):
        settings["calibration"] = (float(recorded["scale"]), float(recorded["offset_cm"]))
    return settings


def _compare(
    distance_log: Any,
    profile: str,
    relationship: RelationshipName | None,
    dominance: Dominance | None,
    sets: list[str] | None,
    compare: CompareOpt | None,
    compare_profiles: str | None,
    plot: Path | None,
    as_json: bool,
) -> None:
    """The same log through each setting: a table (and JSON, and overlaid s traces)."""
    from avoidctl.analysis.replay import trace

    settings: list[tuple[str, Pipeline]] = []
    if compare_profiles is not None:
        for name in [n.strip() for n in compare_profiles.split(",") if n.strip()]:
            settings.append((name, build_pipeline(load_setup(name, sets), relationship, dominance)))
    elif compare is CompareOpt.relationship:
        setup = load_setup(profile, sets)
        settings = [(r.value, build_pipeline(setup, r, dominance)) for r in RelationshipName]
    else:
        setup = load_setup(profile, sets)
        settings = [(d.value, build_pipeline(setup, relationship, d)) for d in Dominance]
    rows, traces = [], []
    for label, pipe in settings:
        summary, frames = trace(pipe, distance_log, label)
        rows.append(
            {
                "setting": label,
                "profile": pipe.setup.loaded.profile.name,
                "relationship": pipe.relationship.value,
                "dominance": pipe.dominance.value,
                **summary.stats(),
            }
        )
        traces.append(frames)
    if plot is not None:
        from avoidctl.analysis.plots import compare_figure, save

        save(
            compare_figure(traces, f"{distance_log.path.name}: accumulated dislike by setting"),
            plot,
        )
    if as_json:
        print(json.dumps(rows))
        return
    from avoidctl.analysis.display import print_comparison

    print_comparison(console(), rows)
    if plot is not None:
        console().print(f"figure written to {plot}")
