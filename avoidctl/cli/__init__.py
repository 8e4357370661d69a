"""The avoidctl command line: thin commands that parse, build the pipeline and print.

Heavy modules (pydantic, pymycobot, numpy) are imported inside the commands that use
them, so ``avoidctl --help`` starts as fast as typer itself.
"""

import contextlib
import errno
import json
import sys
from collections.abc import Callable, Iterator
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.step.names import PI_ARM_PORT, Dominance, RelationshipName

if TYPE_CHECKING:
    from avoidctl.config.pipeline import Pipeline, Setup


app = typer.Typer(
    help=(
        "Run a myCobot 280 that endures, then avoids, a hand coming too close "
        "(accumulated dislike s_t = a*exp(b*d_t) + c*s_{t-1}, 10 fps)."
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
)
profiles_app = typer.Typer(
    help="List, show, check and create personality profiles.", no_args_is_help=True
)
app.add_typer(profiles_app, name="profiles")


def _version(show: bool) -> None:
    if show:
        from avoidctl import __version__

        print(f"avoidctl {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """Run a myCobot 280 that endures, then avoids, a hand coming too close."""


motions_app = typer.Typer(help="List, show, check and preview motion files.", no_args_is_help=True)
app.add_typer(motions_app, name="motions")
sim_app = typer.Typer(
    help="Virtual devices on pseudo-terminals that speak the real wire protocols.",
    no_args_is_help=True,
)
app.add_typer(sim_app, name="sim")
calibrate_app = typer.Typer(
    help="Calibrate the sensor and the neutral pose, and fit dislike curves. Alone: the "
    "sensor, then the pose.",
    invoke_without_command=True,
)
app.add_typer(calibrate_app, name="calibrate")

ProfileOpt = Annotated[
    str,
    typer.Option(
        "--profile",
        "-p",
        help=(
            "Profile name (looked up in ./personalities, the config dir, then the shipped "
            "ones) or a YAML path."
        ),
    ),
]
RelOpt = Annotated[
    RelationshipName | None,
    typer.Option(
        "--relationship", "-r", help="Who approaches; default: the profile's own `relationship`."
    ),
]
DomOpt = Annotated[
    Dominance | None,
    typer.Option(
        "--dominance", "-d", help="The robot's Dominance; default: the profile's own `dominance`."
    ),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help=(
            "Override one profile value for this run, e.g. friend.tolerance=0.9 or "
            "decay=0.8 (repeatable)."
        ),
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON for programs instead of tables.")]
SensorOpt = Annotated[
    str | None,
    typer.Option(
        "--sensor", help="Arduino port (device path or pyserial URL); default: found by USB."
    ),
]
ArmPortOpt = Annotated[str, typer.Option("--arm", help="myCobot 280 port.")]
YesOpt = Annotated[
    bool, typer.Option("--yes", help="Do not ask before releasing the servos (scripts).")
]


def _console() -> Any:
    from rich.console import Console

    return Console()


def _load(profile: str, sets: list[str] | None) -> "Setup":
    from avoidctl.config.pipeline import load

    return load(profile, sets or [])


def _pipeline(
    setup: "Setup",
    relationship: RelationshipName | None,
    dominance: Dominance | None,
    calibration: tuple[float, float] = (1.0, 0.0),
) -> "Pipeline":
    from avoidctl.config.pipeline import Pipeline

    return Pipeline.build(setup, relationship, dominance, calibration)


def _validate_each(files: list[Path], check: Callable[[Path], object]) -> None:
    """Check every file, print each one's verdict, exit 2 if any failed."""
    from avoidctl.errors import InputError

    failed = False
    for path in files:
        try:
            check(path)
            print(f"{path}: ok")
        except InputError as exc:
            failed = True
            print(exc, file=sys.stderr)
    if failed:
        raise typer.Exit(2)


class CompareOpt(StrEnum):
    relationship = "relationship"
    dominance = "dominance"


@app.command()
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
    from avoidctl.analysis.log import read_distance_log
    from avoidctl.errors import check_output_path

    if plot is not None:
        from avoidctl.analysis.plots import check_output

        check_output(plot, "--plot")
    if out is not None:
        check_output_path(out, "--out", not_same_as=log)
    distance_log = read_distance_log(log)
    if compare is not None or compare_profiles is not None:
        if out is not None:
            raise _usage("--out writes one replay's frames; it does not go with a comparison")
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
    pipeline = _pipeline(_load(profile or "default", set_), relationship, dominance, scale_offset)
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

    print_summary(_console(), pipeline, summary, log, out)
    if plot is not None:
        _console().print(f"figure written to {plot}")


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
            settings.append((name, _pipeline(_load(name, sets), relationship, dominance)))
    elif compare is CompareOpt.relationship:
        setup = _load(profile, sets)
        settings = [(r.value, _pipeline(setup, r, dominance)) for r in RelationshipName]
    else:
        setup = _load(profile, sets)
        settings = [(d.value, _pipeline(setup, relationship, d)) for d in Dominance]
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

    print_comparison(_console(), rows)
    if plot is not None:
        _console().print(f"figure written to {plot}")


@app.command()
def run(
    profile: ProfileOpt = "default",
    relationship: RelOpt = None,
    dominance: DomOpt = None,
    set_: SetOpt = None,
    sensor: SensorOpt = None,
    sensor_baud: Annotated[int, typer.Option(help="Sensor baud rate.")] = 115200,
    arm: Annotated[
        str | None,
        typer.Option(
            help="myCobot 280 port, or 'none' to run without an arm; default /dev/ttyAMA0 "
            "(the myCobot 280 Pi's own)."
        ),
    ] = None,
    arm_baud: Annotated[
        int, typer.Option(help="Arm baud rate (1000000 on the myCobot 280 Pi).")
    ] = 1_000_000,
    duration: Annotated[
        float | None,
        typer.Option(
            min=0.1, help="End after this many seconds of loop, from the first frame (>= 0.1)."
        ),
    ] = None,
    log: Annotated[
        Path | None,
        typer.Option(
            help=(
                "Frame CSV to write (a sidecar .json goes beside it); "
                "default runs/<time>-<rel>-<dom>.csv."
            )
        ),
    ] = None,
    live: Annotated[
        bool, typer.Option("--live/--no-live", help="Live panel (when output is a terminal).")
    ] = True,
    sim: Annotated[
        bool,
        typer.Option(
            "--sim", help="Use a virtual Arduino and myCobot with a scripted scene: no hardware."
        ),
    ] = False,
    calibration: Annotated[
        str | None,
        typer.Option(
            help="Sensor calibration file, or 'none'; default: the one saved by `avoidctl "
            "calibrate sensor` for this sensor, if any."
        ),
    ] = None,
) -> None:
    """Run the robot live at 10 fps: sensor -> dislike -> motion -> arm, logged frame by frame.

    Exit status: 0 at the end of --duration, 130 on Ctrl-C, 143 on SIGTERM, 3 when the
    sensor is lost, 4 when the arm is lost, 2 for bad input, 1 when its output closes
    (a pipe that ended) or on an unexpected error. On every stop the arm returns slowly
    to neutral and stays powered with its servos held.
    """
    from avoidctl.live.run import RunOptions
    from avoidctl.live.run import run as run_loop

    if sim and (sensor is not None or arm is not None):
        raise _usage("--sim brings its own virtual sensor and arm: leave out --sensor and --arm")

    pipeline = _pipeline(_load(profile, set_), relationship, dominance)
    options = RunOptions(
        sensor=sensor,
        sensor_baud=sensor_baud,
        arm=arm or PI_ARM_PORT,
        arm_baud=arm_baud,
        duration_s=duration,
        log=log,
        live=live,
        sim=sim,
        overrides=set_ or [],
        calibration=calibration,
    )
    raise typer.Exit(run_loop(pipeline, options))


@app.command()
def sweep(
    logs: Annotated[
        list[Path], typer.Argument(metavar="LOG", help="One or more distance logs (CSV).")
    ],
    relationship: Annotated[
        RelationshipName, typer.Option("--relationship", "-r", help="Who approaches (required).")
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
    from avoidctl.analysis.log import read_distance_log
    from avoidctl.analysis.sweep import METRICS, parse_param, run_sweep

    params = [parse_param(spec) for spec in param]
    keys = [p.key for p in params]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise _usage(f"--param {', '.join(twice)} is given more than once: give each key once")
    if out is not None:
        from avoidctl.errors import check_output_path

        for path in logs:
            check_output_path(out, "--out", not_same_as=path)
    if metric not in METRICS:
        raise _usage(f"--metric must be one of {', '.join(METRICS)}")
    if plot is not None:
        from avoidctl.analysis.plots import check_output

        check_output(plot, "--plot")
        if len(params) != 2:
            raise _usage("--plot draws a heatmap of two parameters: give exactly two --param")
    setup = _load(profile, set_)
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


def _usage(message: str) -> Exception:
    from avoidctl.errors import InputError

    return InputError(message)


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


@calibrate_app.callback()
def calibrate(
    ctx: typer.Context,
    sensor: SensorOpt = None,
    arm: ArmPortOpt = PI_ARM_PORT,
    profile: ProfileOpt = "default",
    yes: YesOpt = False,
) -> None:
    """Walk through the sensor calibration, then the neutral pose."""
    if ctx.invoked_subcommand is not None:
        return
    calibrate_sensor(sensor=sensor)
    calibrate_pose(arm=arm, profile=profile, yes=yes)


@calibrate_app.command("sensor")
def calibrate_sensor(
    sensor: SensorOpt = None,
    sensor_baud: Annotated[int, typer.Option(help="Sensor baud rate.")] = 115200,
    at: Annotated[
        str, typer.Option(help="True distances to hold the object at, cm.")
    ] = "10,30,60,120",
    samples: Annotated[int, typer.Option(min=2, help="Readings per distance.")] = 20,
    from_csv: Annotated[
        Path | None, typer.Option(help="Fit from recorded pairs (columns true_cm, raw_cm) instead.")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Where to save it; default: per sensor, in the config dir."
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Fit distance = scale * raw + offset: hold a flat object at each distance, press
    Enter, and the Arduino's readings are taken (dropouts and outliers ignored)."""
    from avoidctl.config import calibration as cal

    serial_number = None
    if from_csv is not None:
        stations = cal.stations_from_csv(from_csv)
    else:
        try:
            distances = [float(x) for x in at.split(",") if x.strip()]
        except ValueError:
            raise _usage(
                "--at expects distances in cm separated by commas, e.g. 10,30,60"
            ) from None
        if len(distances) < 2 or any(d <= 0 for d in distances):
            raise _usage("--at needs two positive distances at least")
        stations, serial_number = _measure(sensor, sensor_baud, distances, samples, quiet=as_json)
    result = cal.fit(stations, serial_number)
    target = out or cal.default_path(serial_number)
    cal.save(result, target)
    if as_json:
        print(json.dumps({k: v for k, v in result.as_json().items() if k != "sensor"}))
        return
    for station in stations:
        st = station.summary()
        mean = "-" if st["mean_cm"] is None else f"{st['mean_cm']:.2f}"
        std = "-" if st["std_cm"] is None else f"{st['std_cm']:.2f}"
        rate = "" if st["rate_hz"] is None else f", {st['rate_hz']:.1f} readings/s"
        print(f"{st['true_cm']:g} cm: mean {mean} cm, std {std}, {st['dropouts']} dropouts{rate}")
    print(f"distance = {result.scale:.5f} * raw + {result.offset_cm:.3f} cm")
    for true, residual in result.residual_cm.items():
        print(f"  residual at {true} cm: {residual:+.3f} cm")
    print(f"saved to {target}")


def _measure(
    port: str | None, baud: int, distances: list[float], samples: int, quiet: bool
) -> tuple[list[Any], str | None]:
    import time

    from avoidctl.config.calibration import Station
    from avoidctl.devices.sensor import NoEcho, Sensor, detect_port

    serial_number = None
    if port is None:
        port, serial_number = detect_port()
    sensor = Sensor(port, baud)
    sensor.open()
    stations = []
    out = sys.stderr if quiet else sys.stdout
    try:
        for distance in distances:
            print(
                f"Hold a flat object {distance:g} cm in front of the sensor, then press Enter.",
                file=out,
                flush=True,
            )
            sys.stdin.readline()
            sensor.drain()
            station = Station(distance)
            start = time.monotonic()
            deadline = start + 2.0 + samples * 0.5
            while len(station.raw) < samples and time.monotonic() < deadline:
                for value in sensor.lines():
                    station.raw.append(None if isinstance(value, NoEcho) else value)
                time.sleep(0.01)
            station.raw.extend([None] * (samples - len(station.raw)))
            station.raw = station.raw[:samples]
            station.seconds = time.monotonic() - start
            stations.append(station)
    finally:
        sensor.close()
    return stations, serial_number


class Interrupted(Exception):
    """Ctrl-C while the servos are released: they are held again, nothing is written,
    and the command ends with status 130 (click would turn a KeyboardInterrupt into 1)."""


@contextlib.contextmanager
def _released_arm(port: str, baud: int, yes: bool, what: str) -> Iterator[Any]:
    """The arm with its servos released for hand-guiding, after a warning and a
    confirmation; the servos are held again however the block ends."""
    from avoidctl.devices.arm import MyCobotArm

    print(
        f"WARNING: to {what}, the servos will be released and the arm will go limp. "
        "Hold the arm now so that it cannot fall.",
        flush=True,
    )
    if not yes:
        print("Type yes and Enter to release the servos: ", end="", flush=True)
        if sys.stdin.readline().strip().lower() not in ("y", "yes"):
            raise _usage("not confirmed: the servos were not released and nothing was changed")
    import signal

    def interrupted(signum: int, _frame: object) -> None:
        raise Interrupted(signum)

    arm = MyCobotArm(port, baud)
    arm.open()
    previous = signal.signal(signal.SIGINT, interrupted)
    try:
        arm.connect()
        arm.release()
        try:
            yield arm
        finally:
            arm.hold()
            print("servos held again", flush=True)
    finally:
        signal.signal(signal.SIGINT, previous)
        arm.close()


@calibrate_app.command("pose")
def calibrate_pose(
    arm: ArmPortOpt = PI_ARM_PORT,
    arm_baud: Annotated[int, typer.Option(help="Arm baud rate.")] = 1_000_000,
    profile: ProfileOpt = "default",
    yes: YesOpt = False,
) -> None:
    """Set the neutral waiting pose by hand: the servos are released, you pose the arm,
    Enter reads its angles, the servos are held again, and the pose (checked against the
    envelope) is written into the profile, keeping its comments."""
    from avoidctl.config.profile_edit import edit_profile

    setup = _load(profile, None)
    path = _writable_profile(setup)
    limits = setup.loaded.profile.safety.joint_limits_deg
    with _released_arm(arm, arm_baud, yes, "set the neutral pose") as cobot:
        print("Put the arm in its neutral waiting pose, then press Enter.", flush=True)
        sys.stdin.readline()
        angles = [round(a, 2) for a in cobot.angles()]
    outside = [
        f"J{j + 1} = {a:g} outside [{lo:g}, {hi:g}]"
        for j, (a, (lo, hi)) in enumerate(zip(angles, limits, strict=True))
        if not lo <= a <= hi
    ]
    if outside:
        raise _usage(f"the pose is outside the envelope ({'; '.join(outside)}): nothing written")
    edit_profile(path, [(("robot", "neutral_deg", j), a) for j, a in enumerate(angles)])
    print(f"neutral pose {angles} written to {path}")


@calibrate_app.command("show")
def calibrate_show(as_json: JsonOpt = False) -> None:
    """List the saved sensor calibrations."""
    from avoidctl.config import calibration as cal
    from avoidctl.errors import InputError

    folder = cal.default_path(None).parent
    rows = []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            rows.append({"path": str(path), **cal.load(path).as_json()})
        except InputError as exc:
            rows.append({"path": str(path), "error": str(exc)})
    if as_json:
        print(json.dumps(rows))
        return
    if not rows:
        print(f"no saved calibration in {folder}; make one with: avoidctl calibrate sensor")
    for row in rows:
        if "error" in row:
            print(f"{row['path']}: {row['error']}")
        else:
            print(f"{row['path']}: distance = {row['scale']:.5f} * raw + {row['offset_cm']:.3f} cm")


@calibrate_app.command("curve")
def calibrate_curve(
    relationship: Annotated[
        RelationshipName, typer.Option("--relationship", "-r", help="Whose curve.")
    ],
    point: Annotated[
        list[str] | None,
        typer.Option(
            "--point",
            metavar="CM:N",
            help="DISTANCE_CM:N, twice: the curve passes exactly through both.",
        ),
    ] = None,
    zone: Annotated[
        str | None,
        typer.Option(
            help="Instead of --point: a Hall zone (intimate, personal, social, public); the "
            "curve passes through the profile's zone_n.near at its near bound and "
            "zone_n.far at its far bound."
        ),
    ] = None,
    profile: ProfileOpt = "default",
    write: Annotated[
        bool, typer.Option("--write", help="Store the curve in the profile file.")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Fit n = a*exp(b*d) exactly through two points; show frames to avoidance at 10, 20,
    30, 50 and 100 cm with the relationship's tolerance and decay; --write stores it,
    keeping the file's comments and layout."""
    from avoidctl.config.profile import Anchor, Relationship
    from avoidctl.live.briefing import frames_to_avoidance
    from avoidctl.step.names import HALL_ZONES_CM

    if zone is not None:
        if point:
            raise _usage("give either --zone or two --point, not both")
        if zone not in HALL_ZONES_CM:
            raise _usage(f"--zone must be one of {', '.join(HALL_ZONES_CM)}")
        near, far = HALL_ZONES_CM[zone]
        convention = _load(profile, None).loaded.profile.zone_n
        point = [f"{near:g}:{convention.near!r}", f"{far:g}:{convention.far!r}"]
    if not point or len(point) != 2:
        raise _usage("--point is needed exactly twice: --point D1:N1 --point D2:N2 (or --zone)")
    try:
        anchors = [
            Anchor(distance_cm=float(p.split(":")[0]), n=float(p.split(":")[1])) for p in point
        ]
    except (ValueError, IndexError):
        raise _usage("--point expects DISTANCE_CM:N with numbers, e.g. --point 30:0.25") from None
    except Exception as exc:  # pydantic: negative or non-finite
        raise _usage(f"--point: {exc}") from None
    try:
        rel = Relationship(
            anchors=(anchors[0], anchors[1]), personal_space_cm=1, tolerance=1, max_dislike=2
        )
    except Exception as exc:
        message = str(exc).split("\n")[-2].strip() if "\n" in str(exc) else str(exc)
        raise _usage(
            f"--point: no curve a*exp(b*d) with b < 0 passes through both: {message}"
        ) from None
    a, b = rel.curve()
    name = relationship.value
    setup = _load(profile, [f"{name}.a={a!r}", f"{name}.b={b!r}"])
    table = frames_to_avoidance(_pipeline(setup, relationship, None), (10, 20, 30, 50, 100))
    if write:
        _write_curve(setup, name, a, b, anchors)
    if as_json:
        print(json.dumps({"relationship": name, "a": a, "b": b, "frames_to_avoidance": table}))
        return
    print(f"{name}: n = {a:.6g} * exp({b:.6g} * d)")
    for distance, frames in table.items():
        shown = (
            "endured, never avoided"
            if frames is None
            else f"avoided at frame {frames} ({frames / 10:.1f} s)"
        )
        print(f"  a hand held at {distance} cm: {shown}")
    if write:
        print(f"written to {setup.loaded.path}")


def _writable_profile(setup: "Setup") -> Path:
    """The profile file to write into: never one shipped with avoidctl."""
    from avoidctl.config import library

    path = setup.loaded.path.resolve()
    if path.is_relative_to(library.packaged_dir("personalities").resolve()):
        raise _usage(
            f"{path} is a profile shipped with avoidctl: copy it first with "
            "`avoidctl profiles new NAME` and give --profile NAME"
        )
    return setup.loaded.path


def _write_curve(setup: "Setup", name: str, a: float, b: float, anchors: list[Any]) -> None:
    """a and b into the profile; a relationship given by anchors gets the two points as
    its anchors (the same curve), so that no line of the file, nor its comment, is lost."""
    from avoidctl.config.profile_edit import edit_profile

    path = _writable_profile(setup)
    given = setup.loaded.doc.data["relationships"][name]
    where: tuple[str | int, ...] = ("relationships", name)
    changes: list[tuple[tuple[str | int, ...], Any]]
    if "anchors" in given:
        changes = []
        for i, anchor in enumerate(anchors):
            changes.append(((*where, "anchors", i, "distance_cm"), anchor.distance_cm))
            changes.append(((*where, "anchors", i, "n"), anchor.n))
    else:
        changes = [((*where, "a"), a), ((*where, "b"), b)]
    edit_profile(path, changes)


@sim_app.command("arduino")
def sim_arduino(
    scenario: Annotated[
        str,
        typer.Option(
            help="'approach' (walk in, hold at 30 cm, then 10 cm, leave) or a distance-log CSV."
        ),
    ] = "approach",
    noise: Annotated[
        bool, typer.Option(help="HC-SR04-like jitter, dropouts, 0 cm and ~3300 cm spikes.")
    ] = False,
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
) -> None:
    """Serve a virtual Arduino + HC-SR04 on a pseudo-terminal until stopped (Ctrl-C)."""
    from avoidctl.devices.virtual.arduino import VirtualArduino
    from avoidctl.devices.virtual.scenes import load_scene

    device = VirtualArduino(load_scene(scenario), noise=noise, link=link).start()
    _serve(device, f"virtual Arduino on {device.path}  (avoidctl run --sensor {device.path} ...)")


@sim_app.command("mycobot")
def sim_mycobot(
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
) -> None:
    """Serve a virtual myCobot 280 (Atom protocol, as pymycobot speaks it) until stopped."""
    from avoidctl.devices.virtual.mycobot import VirtualMyCobot

    device = VirtualMyCobot(link=link).start()
    _serve(device, f"virtual myCobot 280 on {device.path}  (avoidctl run --arm {device.path} ...)")


def _serve(device: Any, banner: str) -> None:
    import signal
    import threading

    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    print(banner, flush=True)
    try:
        done.wait()
    finally:
        device.stop()


@profiles_app.command("list")
def profiles_list(as_json: JsonOpt = False) -> None:
    """List the profiles that can be named, the first found in the search order winning."""
    from avoidctl.config import library
    from avoidctl.config.yamlfile import read_yaml
    from avoidctl.errors import InputError

    rows = []
    for entry in library.entries("personalities"):
        try:
            data = read_yaml(entry.path).data
            description = str(data.get("description", "")) if isinstance(data, dict) else ""
        except InputError:
            description = "(unreadable: run `avoidctl profiles validate`)"
        rows.append(
            {"name": entry.name, "description": description.strip(), "path": str(entry.path)}
        )
    if as_json:
        print(json.dumps(rows))
        return
    from rich.table import Table

    table = Table("name", "description", "path")
    for row in rows:
        table.add_row(row["name"], row["description"], row["path"])
    _console().print(table)


@profiles_app.command("show")
def profiles_show(
    name: Annotated[str, typer.Argument(help="Profile name or path.")] = "default",
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show a profile resolved: a and b fitted, decays filled in, the safety envelope."""
    from avoidctl.config.profile import resolved

    data = resolved(_load(name, set_).loaded)
    if as_json:
        print(json.dumps(data))
        return
    from avoidctl.analysis.display import print_profile

    print_profile(_console(), data)


@profiles_app.command("validate")
def profiles_validate(
    files: Annotated[
        list[Path], typer.Argument(metavar="FILE", help="Profile YAML files to check.")
    ],
) -> None:
    """Check profile files; print every problem with its file, line and field (exit 2 if any)."""
    from avoidctl.config.pipeline import load

    _validate_each(files, lambda path: load(str(path)))


@profiles_app.command("curves")
def profiles_curves(
    name: Annotated[str, typer.Argument(help="Profile name or path.")] = "default",
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG, SVG or PDF to write.")] = Path(
        "curves.png"
    ),
    set_: SetOpt = None,
) -> None:
    """Draw the paper's Fig. 1: momentary dislike against distance for each relationship,
    with Hall's zones, the sensor's range and each personal-space cut-off (plot extra)."""
    from avoidctl.analysis.plots import check_output, curves_figure, save

    check_output(out)
    p = _load(name, set_).loaded.profile
    curves = []
    for rel in RelationshipName:
        r = p.relationships.get(rel)
        a, b = r.curve()
        curves.append((rel.value, a, b, r.personal_space_cm))
    title = f"momentary dislike n = a·exp(b·d), profile {p.name}"
    save(curves_figure(curves, (p.clamp.min_cm, p.clamp.max_cm), title), out)
    print(f"wrote {out}")


@profiles_app.command("schema")
def profiles_schema() -> None:
    """Print the profile JSON Schema (for editors: `# yaml-language-server: $schema=...`)."""
    from avoidctl.config.profile import profile_schema

    print(json.dumps(profile_schema(), indent=2))


@profiles_app.command("new")
def profiles_new(
    name: Annotated[str, typer.Argument(help="Name of the new profile (a file NAME.yaml).")],
    folder: Annotated[Path, typer.Option("--dir", help="Where to write it.")] = Path(
        "personalities"
    ),
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Copy the default profile, comments and all, to ./personalities/NAME.yaml to edit."""
    from avoidctl.config.profile import new_profile

    path = new_profile(name, folder, force=force)
    print(f"wrote {path}; edit it, then: avoidctl profiles validate {path}")


@motions_app.command("list")
def motions_list(profile: ProfileOpt = "default", as_json: JsonOpt = False) -> None:
    """List motion files: name, kind, nominal duration and the Dominance that uses each."""
    from avoidctl.config import library
    from avoidctl.config.motion import load_motion
    from avoidctl.errors import InputError

    used: dict[str, list[str]] = {}
    prof = _load(profile, None).loaded.profile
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
    _console().print(table)


@motions_app.command("show")
def motions_show(
    name: Annotated[str, typer.Argument(help="Motion name or path.")],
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
    from avoidctl.analysis.display import print_motion

    print_motion(_console(), motion, loaded.path)


@motions_app.command("validate")
def motions_validate(
    files: Annotated[
        list[Path], typer.Argument(metavar="FILE", help="Motion YAML files to check.")
    ],
    profile: ProfileOpt = "default",
) -> None:
    """Check motion files, and that their keyframes stay inside the profile's envelope at
    full intensity; every problem with its file, line and field (exit 2 if any)."""
    from avoidctl.config.motion import check_in_envelope, load_motion

    prof = _load(profile, None).loaded.profile
    _validate_each(files, lambda path: check_in_envelope(load_motion(str(path)), prof))


@motions_app.command("record")
def motions_record(
    name: Annotated[str, typer.Argument(help="Name of the new motion (motions/NAME.yaml).")],
    kind: Annotated[str, typer.Option(help="endurance or avoidance.")],
    arm: ArmPortOpt = PI_ARM_PORT,
    arm_baud: Annotated[int, typer.Option(help="Arm baud rate.")] = 1_000_000,
    profile: ProfileOpt = "default",
    folder: Annotated[Path, typer.Option("--dir", help="Where to write it.")] = Path("motions"),
    yes: YesOpt = False,
) -> None:
    """Author a motion by hand: the servos are released, you pose the arm; Enter captures
    a keyframe (timed since the last one), u undoes the last, q finishes. The file is
    written as offsets from neutral, checked against the envelope; the servos are held
    again whatever happens, and nothing half-done is written."""
    from avoidctl.config.recording import capture_time, write_recorded

    if kind not in ("endurance", "avoidance"):
        raise _usage("--kind must be endurance or avoidance")
    target = folder / f"{name.removesuffix('.yaml')}.yaml"
    if target.exists():
        raise _usage(f"{target} already exists: choose another name")
    if not folder.is_dir():
        raise _usage(f"the folder {folder} does not exist (--dir)")
    setup = _load(profile, None)
    frames: list[tuple[float, list[float]]] = []
    with _released_arm(arm, arm_baud, yes, "record a motion") as cobot:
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
        raise _usage("no keyframe captured: nothing written")
    write_recorded(target, name.removesuffix(".yaml"), kind, frames, setup.loaded.profile)
    print(f"wrote {target}; see it with: avoidctl motions preview {target}")


@motions_app.command("preview")
def motions_preview(
    name: Annotated[str, typer.Argument(help="Motion name or path.")],
    intensity: Annotated[
        float, typer.Option(min=0.0, max=1.0, help="s/e_th for endurance, s/e_max for avoidance.")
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
    from avoidctl.analysis.plots import check_output, save_motion_preview
    from avoidctl.config.motion import check_in_envelope, load_motion
    from avoidctl.config.pipeline import animator_for
    from avoidctl.step.animate import sample

    target = out or Path(f"{Path(name).stem}.png")
    check_output(target)
    setup = _load(profile, None)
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


OUTPUT_ERRORS = (errno.ENOSPC, errno.EFBIG, errno.EIO)


def main() -> None:
    """Console entry point: a user's mistake is a message and exit 2, never a traceback."""
    from avoidctl.errors import InputError, drop_stdout

    try:
        app()
    except InputError as exc:
        print(f"avoidctl: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except Interrupted:
        print("avoidctl: interrupted: the servos are held, nothing was written", file=sys.stderr)
        sys.exit(130)
    except OSError as exc:
        if exc.errno not in OUTPUT_ERRORS:
            raise
        drop_stdout()
        print(f"avoidctl: error: cannot write the output: {exc.strerror}", file=sys.stderr)
        sys.exit(1)
