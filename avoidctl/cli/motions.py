"""`avoidctl motions`: list, show, check, record by hand and preview motion files."""

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from avoidctl.cli.handguide import released_arm
from avoidctl.cli.options import (
    ArmPortOpt,
    JsonOpt,
    MotionArg,
    ProfileOpt,
    RelOpt,
    YesOpt,
    choice_option,
    console,
    load_setup,
    usage_error,
    validate_each,
)
from avoidctl.step.names import PI_ARM_PORT, Dominance

motions_app = typer.Typer(help="List, show, check and preview motion files.", no_args_is_help=True)


class MotionKind(StrEnum):
    """What `motions record --kind` takes: the motion model's kinds, without importing the
    model (pydantic) to read a command line."""

    endurance = "endurance"
    avoidance = "avoidance"


@motions_app.command("list", short_help="List motion files: kind, length, Dominance.")
def motions_list(profile: ProfileOpt = "default", as_json: JsonOpt = False) -> None:
    """List motion files: name, kind, nominal duration and the Dominance that uses each."""
    from avoidctl.config import library
    from avoidctl.config.motion import load_motion
    from avoidctl.errors import InputError

    used: dict[str, list[str]] = {}
    prof = load_setup(profile, None).loaded.profile
    for dominance in Dominance:
        pair = prof.motions.get(dominance)
        for name in (pair.endurance, pair.avoidance):
            used.setdefault(name, []).append(dominance.value)
    rows = []
    for entry in library.entries("motions"):
        row: dict[str, Any] = {
            "name": entry.name,
            "path": str(entry.path),
            "dominance": used.get(entry.name, []),
        }
        try:
            motion = load_motion(str(entry.path)).motion
            row.update(kind=motion.kind.value, duration_s=motion.duration_s, error=None)
        except InputError as exc:
            row.update(kind=None, duration_s=None, error=str(exc.problems[0]))
        rows.append(row)
    if as_json:
        print(json.dumps(rows))
        return
    from rich.table import Table

    table = Table("name", "kind", "duration s", "dominance", "path")
    for row in rows:
        kind = row["kind"] or f"[red]invalid[/]: {row['error']}"
        duration = "" if row["duration_s"] is None else f"{row['duration_s']:g}"
        table.add_row(row["name"], kind, duration, ", ".join(row["dominance"]), row["path"])
    console().print(table)


@motions_app.command("show", short_help="Show a motion's settings and keyframes.")
def motions_show(
    name: MotionArg,
    as_json: JsonOpt = False,
) -> None:
    """Show a motion's settings and its keyframes as a table."""
    from avoidctl.config.motion import load_motion

    loaded = load_motion(name)
    motion = loaded.motion
    if as_json:
        print(
            json.dumps(
                {
                    **motion.model_dump(mode="json"),
                    "duration_s": motion.duration_s,
                    "path": str(loaded.path),
                }
            )
        )
        return
    from avoidctl.cli.display import print_motion

    print_motion(console(), motion, loaded.path)


@motions_app.command("validate", short_help="Check motion files against a profile's envelope.")
def motions_validate(
    files: Annotated[
        list[Path], typer.Argument(metavar="FILE", help="Motion YAML files to check.")
    ],
    profile: ProfileOpt = "default",
) -> None:
    """Check motion files, and that their keyframes stay inside the profile's envelope at
    full intensity; every problem with its file, line and field (exit 2 if any)."""
    from avoidctl.config.motion import check_in_envelope, load_motion

    prof = load_setup(profile, None).loaded.profile
    validate_each(files, lambda path: check_in_envelope(load_motion(str(path)), prof))


@motions_app.command("record", short_help="Author a motion by posing the arm by hand.")
def motions_record(
    name: Annotated[str, typer.Argument(help="Name of the new motion (motions/NAME.yaml).")],
    kind: Annotated[
        MotionKind,
        choice_option(
            MotionKind,
            "--kind",
            help="endurance (played while the robot endures) or avoidance (played once).",
        ),
    ],
    arm: ArmPortOpt = PI_ARM_PORT,
    arm_baud: Annotated[int, typer.Option(metavar="BAUD", help="Arm baud rate.")] = 1_000_000,
    profile: ProfileOpt = "default",
    folder: Annotated[Path, typer.Option("--dir", metavar="DIR", help="Where to write it.")] = Path(
        "motions"
    ),
    yes: YesOpt = False,
) -> None:
    """Author a motion by hand: the servos are released, you pose the arm; Enter captures
    a keyframe (timed since the last one), u undoes the last, q finishes. The file is
    written as offsets from neutral, checked against the envelope; the servos are held
    again whatever happens, and nothing half-done is written."""
    from avoidctl.config.recording import capture_time, write_recorded

    target = folder / f"{name.removesuffix('.yaml')}.yaml"
    if target.exists():
        raise usage_error(f"{target} already exists: choose another name")
    if not folder.is_dir():
        raise usage_error(f"the folder {folder} does not exist (--dir)")
    setup = load_setup(profile, None)
    frames: list[tuple[float, list[float]]] = []
    with released_arm(arm, arm_baud, yes, "record a motion") as cobot:
        print("Pose the arm. Enter: keyframe; u: undo the last; q: finish.", flush=True)
        last = capture_time()
        while True:
            line = sys.stdin.readline()
            command = line.strip().lower()
            if line == "" or command == "q":
                break
            if command == "u":
                if frames:
                    frames.pop()
                print(f"{len(frames)} keyframes", flush=True)
                continue
            now = capture_time()
            frames.append((now - last, [round(a, 2) for a in cobot.angles()]))
            last = now
            print(
                f"keyframe {len(frames)} after {frames[-1][0]:.1f} s: {frames[-1][1]}", flush=True
            )
    if not frames:
        raise usage_error("no keyframe captured: nothing written")
    write_recorded(target, name.removesuffix(".yaml"), kind.value, frames, setup.loaded.profile)
    print(f"wrote {target}; see it with: avoidctl motions preview {target}")


@motions_app.command("preview", short_help="Draw a motion as the arm would play it.")
def motions_preview(
    name: MotionArg,
    intensity: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=1.0,
            metavar="0..1",
            help="s/e_th for endurance, s/e_max for avoidance.",
        ),
    ] = 1.0,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="FILE.png, .svg, .pdf or .gif (animated); default NAME.png."
        ),
    ] = None,
    profile: ProfileOpt = "default",
    relationship: RelOpt = None,
) -> None:
    """Draw a motion as the arm would play it: joint angles over time, and side and top
    views of the myCobot 280 at its keyframes, the sensor side marked (needs the plot extra)."""
    from avoidctl.analysis.figures.motion import save_motion_preview
    from avoidctl.analysis.figures.output import check_output
    from avoidctl.config.motion import check_in_envelope, load_motion
    from avoidctl.config.pipeline import animator_for
    from avoidctl.step.animate import sample

    target = out or Path(f"{Path(name).stem}.png")
    check_output(target)
    setup = load_setup(profile, None)
    loaded = load_motion(name)
    check_in_envelope(loaded, setup.loaded.profile)
    motion = loaded.motion
    animator = animator_for(setup, motion, relationship)
    if motion.kind.value == "endurance":
        rate = animator.endurance.tempo(intensity)
        seconds = motion.duration_s / rate
        times = [k.t / rate for k in motion.keyframes]
    else:
        rate = animator.avoidance.time_scale(intensity)
        seconds = 1.0
        times = [k.t / rate for k in motion.keyframes] + [motion.duration_s / rate]
    commands = sample(animator, motion.kind.value, intensity, seconds)
    title = (
        f"{motion.name} ({motion.kind.value}) at intensity {intensity:g}, "
        f"profile {setup.loaded.profile.name}"
    )
    save_motion_preview(target, title, commands, times, setup.loaded.profile.robot.neutral_deg)
    print(f"wrote {target}")
