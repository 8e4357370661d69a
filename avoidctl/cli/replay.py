"""`avoidctl replay`: the live loop's step over a recorded log, under the run's own settings
or compared across relationships, Dominances or profiles."""

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.options import (
    AudienceOpt,
    DomOpt,
    JsonOpt,
    RelOpt,
    SetOpt,
    build_pipeline,
    choice_option,
    complete_profiles,
    console,
    load_setup,
    note,
    note_idle_audience,
    output_option,
    profile_option,
    usage_error,
)
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName

if TYPE_CHECKING:
    from avoidctl.config.pipeline import Pipeline

SIDECAR_HINT = (
    "the sidecar is what replays the run as it ran; to replay the log without it, give "
    "--ignore-sidecar (and --profile, --set, -r, -d as needed)"
)


class CompareOpt(StrEnum):
    relationship = "relationship"
    dominance = "dominance"
    audience = "audience"


COMPARED_AUDIENCES = (0, 1, 3)  # nobody, one watcher, a full audience (by default)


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
        profile_option(
            help="Profile name or YAML path; default: the run's own, as it ran (stored in the "
            "log's sidecar LOG.run.json), else default."
        ),
    ] = None,
    relationship: RelOpt = None,
    dominance: DomOpt = None,
    set_: SetOpt = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write the frame CSV here; - for standard output."),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            help="Draw the paper's Fig. 2 (or, with a comparison, the s traces) to PNG/SVG/PDF."
        ),
    ] = None,
    compare: Annotated[
        CompareOpt | None,
        choice_option(
            CompareOpt,
            "--compare",
            help="Replay under every relationship, every Dominance, or audiences of 0, 1 "
            "and 3 people watching (honne and tatemae), and compare.",
        ),
    ] = None,
    compare_profiles: Annotated[
        str | None,
        typer.Option(
            metavar="A,B,...",
            autocompletion=complete_profiles,
            help="Replay under each of these profiles and compare (not with --compare).",
        ),
    ] = None,
    calibration: Annotated[
        Path | None,
        typer.Option(
            help="Apply this sensor calibration (from `avoidctl calibrate sensor`) to raw readings."
        ),
    ] = None,
    force_calibration: Annotated[
        bool,
        typer.Option(
            "--force-calibration",
            help="Apply a --calibration unlike any HC-SR04's (scale outside 0.8..1.25, offset "
            "over 5 cm, residuals over 2 cm RMS), with a warning; refused without it.",
        ),
    ] = False,
    ignore_sidecar: Annotated[
        bool,
        typer.Option(
            "--ignore-sidecar",
            help="Do not read the run's sidecar (LOG.run.json) beside the log (replay it as a "
            "plain distance log).",
        ),
    ] = False,
    audience: AudienceOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Run the live loop's per-frame step over a recorded distance log, with no hardware.

    A run's log replays as it ran: the profile and motion files as the run read them (and
    each hot reload, at its frame), its --set values, relationship, Dominance and sensor
    calibration, all from its sidecar LOG.run.json, for any of them not given here. A sidecar
    that is corrupt or belongs to another log is an error (exit 2). The people watching
    come from the log's `audience` column (a run logs it every frame), unless --audience
    gives one number for the whole log.
    """
    from avoidctl.errors import check_output_path
    from avoidctl.records.distance_log import read_distance_log
    from avoidctl.records.frame_log import names_a_stream
    from avoidctl.records.run_files import read_files

    if plot is not None:
        from avoidctl.analysis.figures.output import check_output

        check_output(plot, "--plot")
    out = output_option(out)
    if out is not None:
        others = {"the profile": profile, "the --calibration file": calibration}
        check_output_path(out, "--out", inputs=read_files([log], others))
        if as_json and names_a_stream(out):
            raise usage_error(
                f"--out {out} writes the frames on standard output, where --json would go "
                "too: give one"
            )
    distance_log = read_distance_log(log)
    if distance_log.note is not None:
        note(distance_log.note)
    if compare is not None and compare_profiles is not None:
        raise usage_error("--compare and --compare-profiles do not go together: give one")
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
            audience,
        )
        return
    from avoidctl.analysis.replay.settings import ReplayOptions, settings_for

    given = ReplayOptions(
        profile,
        set_,
        relationship,
        dominance,
        calibration,
        ignore_sidecar,
        SIDECAR_HINT,
        force_calibration,
    )
    settings = settings_for(log, given, _warn)
    if settings.calibration is not None:
        print(f"avoidctl: sensor calibration applied: {settings.calibration}", file=sys.stderr)
    pipeline = settings.pipeline
    if plot is not None:
        from avoidctl.analysis.figures.dislike import dislike_figure
        from avoidctl.analysis.figures.output import save

        summary, frames = settings.trace(distance_log, log.name, audience)
        if out is not None:
            settings.replay(distance_log, out, audience)
        title = (
            f"{log.name}: profile {pipeline.setup.loaded.profile.name}, "
            f"{pipeline.relationship}, Dominance {pipeline.dominance.value}"
        )
        save(dislike_figure(frames, title), plot)
    else:
        summary = settings.replay(distance_log, out, audience)
    note_idle_audience(pipeline, summary.watched)  # --audience, or the log's own column
    if as_json:
        head = {
            "profile": pipeline.setup.loaded.profile.name,
            "relationship": pipeline.relationship.value,
            "dominance": pipeline.dominance.value,
        }
        print(json.dumps({**head, **summary.as_json()}))
        return
    from avoidctl.cli.display import print_summary

    # with the frames on standard output (--out -), the summary goes to standard error
    said = console(stderr=out is not None and names_a_stream(out))
    print_summary(said, pipeline, summary, log, out)
    if settings.switches:
        frames_at = ", ".join(str(frame) for frame, _ in settings.switches)
        plural = "s" if len(settings.switches) > 1 else ""
        said.print(f"the profile reloaded after frame{plural} {frames_at}, as in the run")
    if plot is not None:
        said.print(f"figure written to {plot}")


def _warn(message: str) -> None:
    print(f"avoidctl: warning: {message}", file=sys.stderr)


def _compare(
    distance_log: Any,
    profile: str,
    relationship: RelationshipChoice | None,
    dominance: Dominance | None,
    sets: list[str] | None,
    compare: CompareOpt | None,
    compare_profiles: str | None,
    plot: Path | None,
    as_json: bool,
    audience: int | None,
) -> None:
    """The same log through each setting: a table (and JSON, and overlaid s traces)."""
    from avoidctl.analysis.replay.settings import ReplaySettings

    settings: list[tuple[str, Pipeline]] = []
    audiences: list[int | None] = []
    if compare_profiles is not None:
        for name in [n.strip() for n in compare_profiles.split(",") if n.strip()]:
            settings.append((name, build_pipeline(load_setup(name, sets), relationship, dominance)))
    elif compare is CompareOpt.relationship:
        setup = load_setup(profile, sets)
        settings = [(r.value, build_pipeline(setup, r, dominance)) for r in RelationshipName]
    elif compare is CompareOpt.audience:
        if audience is not None:
            raise usage_error(
                "--compare audience replays 0, 1 and 3 watching: leave out --audience"
            )
        pipe = build_pipeline(load_setup(profile, sets), relationship, dominance)
        if not pipe.setup.loaded.profile.expression.enabled:
            _warn(
                f"profile {pipe.setup.loaded.profile.name} has expression off, so every "
                "audience is shown what is felt: add --set expression.enabled=true"
            )
        settings = [(f"audience {n}", pipe) for n in COMPARED_AUDIENCES]
        audiences = list(COMPARED_AUDIENCES)
    else:
        setup = load_setup(profile, sets)
        settings = [(d.value, build_pipeline(setup, relationship, d)) for d in Dominance]
    rows, traces = [], []
    for k, (label, pipe) in enumerate(settings):
        watching = audiences[k] if audiences else audience
        summary, frames = ReplaySettings(pipe).trace(distance_log, label, watching)
        rows.append(
            {
                "setting": label,
                "profile": pipe.setup.loaded.profile.name,
                "relationship": pipe.relationship.value,
                "dominance": pipe.dominance.value,
                **summary.stats(),
                "felt_avoid_count": len(summary.felt),
                "masked_count": len(summary.masked),
            }
        )
        traces.append(frames)
    if plot is not None:
        from avoidctl.analysis.figures.dislike import compare_figure
        from avoidctl.analysis.figures.output import save

        save(
            compare_figure(traces, f"{distance_log.path.name}: accumulated dislike by setting"),
            plot,
        )
    if as_json:
        print(json.dumps(rows))
        return
    from avoidctl.cli.display import print_comparison

    print_comparison(console(), rows)
    if plot is not None:
        console().print(f"figure written to {plot}")
