"""`avoidctl calibrate`: the sensor's scale and offset, the neutral pose and dislike curves.
The hand-guided arm (servos released, then held again) that `calibrate pose` and `motions
record` use is in handguide.py."""

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.handguide import released_arm
from avoidctl.cli.options import (
    ArmPortOpt,
    JsonOpt,
    ProfileOpt,
    SensorOpt,
    YesOpt,
    build_pipeline,
    choice_option,
    load_setup,
    usage_error,
)
from avoidctl.step.names import HALL_ZONES_CM, PI_ARM_PORT, RelationshipName

if TYPE_CHECKING:
    from avoidctl.config.pipeline import Setup


class Zone(StrEnum):
    """Hall's zones by name, for `calibrate curve --zone` (their bounds: HALL_ZONES_CM)."""

    intimate = "intimate"
    personal = "personal"
    social = "social"
    public = "public"


calibrate_app = typer.Typer(
    help="Calibrate the sensor and the neutral pose, and fit dislike curves. Alone: the "
    "sensor, then the pose.",
    invoke_without_command=True,
)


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


@calibrate_app.command("sensor", short_help="Fit the sensor's scale and offset.")
def calibrate_sensor(
    sensor: SensorOpt = None,
    sensor_baud: Annotated[int, typer.Option(metavar="BAUD", help="Sensor baud rate.")] = 115200,
    at: Annotated[
        str, typer.Option(metavar="CM,CM,...", help="True distances to hold the object at, cm.")
    ] = "10,30,60,120",
    samples: Annotated[int, typer.Option(min=2, help="Readings per distance.")] = 20,
    from_csv: Annotated[
        Path | None, typer.Option(help="Fit from recorded pairs (columns true_cm, raw_cm) instead.")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            "-o",
            help="Where to save it; default: per sensor (by USB serial number, else by port), "
            "in the config dir.",
        ),
    ] = None,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Save the fit even when it is unlike any HC-SR04's: a scale outside "
            "0.8..1.25, an offset over 5 cm, an RMS residual over 2 cm.",
        ),
    ] = False,
    ir: Annotated[
        bool,
        typer.Option(
            help="The Sharp IR sensor (firmware/hcsr04_ir): fit distance = k * volts^p from "
            "--from-csv pairs (true_cm, volts) and print the sketch's IR_K and IR_P.",
        ),
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Fit distance = scale * raw + offset: hold a flat object at each distance, press
    Enter, and the Arduino's readings are taken (dropouts and outliers ignored). A fit
    unlike any HC-SR04's is shown and not saved, unless --force."""
    from avoidctl.config import calibration as cal
    from avoidctl.errors import InputError, Problem
    from avoidctl.records.calibration_tables import stations_from_csv

    if ir:
        from avoidctl.cli.calibrate_ir import calibrate_ir

        return calibrate_ir(from_csv, as_json)

    serial_number = port = None
    if from_csv is not None:
        if sensor is None and out is None:
            raise usage_error(
                "--from-csv: say which sensor the readings are from with --sensor PORT, or "
                "where to save the fit with --out FILE"
            )
        stations = stations_from_csv(from_csv)
        if sensor is not None:
            port, serial_number = sensor, cal.serial_number_of(sensor)
    else:
        try:
            distances = [float(x) for x in at.split(",") if x.strip()]
        except ValueError:
            raise usage_error(
                "--at expects distances in cm separated by commas, e.g. 10,30,60"
            ) from None
        if len(distances) < 2 or any(d <= 0 for d in distances):
            raise usage_error("--at needs two positive distances at least")
        stations, serial_number, port = _measure(
            sensor, sensor_baud, distances, samples, quiet=as_json
        )
    result = cal.fit(stations, serial_number, port)
    source = None if from_csv is None else str(from_csv)
    problems = cal.implausible(result, source)
    usable = result.usable
    if force and usable:  # --force saves an odd fit, never one no reader would load
        problems = []
    if not as_json:
        _report(stations, result)
    if problems:
        raise InputError(
            [
                *problems,
                Problem(
                    f"{result.figures()}: not saved; check the distances and that the sensor "
                    "sees the object square on, and calibrate again"
                    + (" (or give --force to save it anyway)" if usable else ""),
                    source=source,
                ),
            ]
        )
    target = out or cal.default_path(serial_number, port or "")
    cal.save(result, target)
    if as_json:
        hidden = ("sensor", "port")
        print(json.dumps({k: v for k, v in result.as_json().items() if k not in hidden}))
        return
    print(f"saved to {target}")


def _report(stations: list[Any], result: Any) -> None:
    from avoidctl.config.calibration import formula

    for station in stations:
        st = station.summary()
        mean = "-" if st["mean_cm"] is None else f"{st['mean_cm']:.2f}"
        std = "-" if st["std_cm"] is None else f"{st['std_cm']:.2f}"
        rate = "" if st["rate_hz"] is None else f", {st['rate_hz']:.1f} readings/s"
        print(f"{st['true_cm']:g} cm: mean {mean} cm, std {std}, {st['dropouts']} dropouts{rate}")
    print(formula(result.scale, result.offset_cm))
    for true, residual in result.residual_cm.items():
        print(f"  residual at {true} cm: {residual:+.3f} cm")
    print(f"  RMS residual: {result.rms_residual_cm:.3f} cm")


def _measure(
    port: str | None, baud: int, distances: list[float], samples: int, quiet: bool
) -> tuple[list[Any], str | None, str]:
    import time

    from avoidctl.config.calibration import Station, serial_number_of
    from avoidctl.devices.sensor import NoEcho, Sensor, detect_port

    if port is None:
        port, serial_number = detect_port()
    else:
        serial_number = serial_number_of(port)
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
    return stations, serial_number, port


@calibrate_app.command("pose", short_help="Set the neutral waiting pose by hand.")
def calibrate_pose(
    arm: ArmPortOpt = PI_ARM_PORT,
    arm_baud: Annotated[int, typer.Option(metavar="BAUD", help="Arm baud rate.")] = 1_000_000,
    profile: ProfileOpt = "default",
    yes: YesOpt = False,
) -> None:
    """Set the neutral waiting pose by hand: the servos are released, you pose the arm,
    Enter reads its angles, the servos are held again, and the pose (checked against the
    envelope) is written into the profile, keeping its comments."""
    from avoidctl.config.profile_edit import edit_profile

    setup = load_setup(profile, None)
    path = writable_profile(setup)
    limits = setup.loaded.profile.safety.joint_limits_deg
    with released_arm(arm, arm_baud, yes, "set the neutral pose") as cobot:
        print("Put the arm in its neutral waiting pose, then press Enter.", flush=True)
        sys.stdin.readline()
        angles = [round(a, 2) for a in cobot.angles()]
    outside = [
        f"J{j + 1} = {a:g} outside [{lo:g}, {hi:g}]"
        for j, (a, (lo, hi)) in enumerate(zip(angles, limits, strict=True))
        if not lo <= a <= hi
    ]
    if outside:
        raise usage_error(
            f"the pose is outside the envelope ({'; '.join(outside)}): nothing written"
        )
    edit_profile(path, [(("robot", "neutral_deg", j), a) for j, a in enumerate(angles)])
    print(f"neutral pose {angles} written to {path}")


@calibrate_app.command("show", short_help="List the saved sensor calibrations.")
def calibrate_show(as_json: JsonOpt = False) -> None:
    """List the saved sensor calibrations (one per sensor); a file that is not a valid
    calibration is named, with its field, and the status is 2."""
    from avoidctl.config import calibration as cal
    from avoidctl.errors import InputError

    folder = cal.folder()
    rows: list[dict[str, Any]] = []
    problems = []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            rows.append({"path": str(path), **cal.load(path).as_json()})
        except InputError as exc:
            rows.append({"path": str(path), "error": str(exc)})
            problems += exc.problems
            continue
        if path.name == cal.LEGACY_NAME:
            rows[-1]["legacy"] = True
    if as_json:
        print(json.dumps(rows))
    elif not rows:
        print(f"no saved calibration in {folder}; make one with: avoidctl calibrate sensor")
    for row in [] if as_json else rows:
        if "error" in row:
            continue  # on standard error, below
        if row.get("legacy"):
            whose = "an older avoidctl's for any sensor without a serial number: not applied"
        else:
            whose = f"sensor {row['sensor']}" if row["sensor"] else f"port {row['port']}"
        print(f"{row['path']}: {cal.formula(row['scale'], row['offset_cm'])} ({whose})")
    if problems:
        raise InputError(problems)


@calibrate_app.command("curve", short_help="Fit n = a*exp(b*d) through two points.")
def calibrate_curve(
    relationship: Annotated[
        RelationshipName,
        choice_option(RelationshipName, "--relationship", "-r", help="Whose curve."),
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
        Zone | None,
        choice_option(
            Zone,
            "--zone",
            help="Instead of --point: a Hall zone; the curve passes through the profile's "
            "zone_n.near at its near bound and zone_n.far at its far bound.",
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
    from avoidctl.config.relationship import Anchor, Relationship
    from avoidctl.live.briefing import frames_to_avoidance

    if zone is not None:
        if point:
            raise usage_error("give either --zone or two --point, not both")
        near, far = HALL_ZONES_CM[zone]
        convention = load_setup(profile, None).loaded.profile.zone_n
        point = [f"{near:g}:{convention.near!r}", f"{far:g}:{convention.far!r}"]
    if not point or len(point) != 2:
        raise usage_error(
            "--point is needed exactly twice: --point D1:N1 --point D2:N2 (or --zone)"
        )
    try:
        anchors = [
            Anchor(distance_cm=float(p.split(":")[0]), n=float(p.split(":")[1])) for p in point
        ]
    except (ValueError, IndexError):
        raise usage_error(
            "--point expects DISTANCE_CM:N with numbers, e.g. --point 30:0.25"
        ) from None
    except Exception as exc:  # pydantic: negative or non-finite
        raise usage_error(f"--point: {exc}") from None
    try:
        rel = Relationship(
            anchors=(anchors[0], anchors[1]), personal_space_cm=1, tolerance=1, max_dislike=2
        )
    except Exception as exc:
        message = str(exc).split("\n")[-2].strip() if "\n" in str(exc) else str(exc)
        raise usage_error(
            f"--point: no curve a*exp(b*d) with b < 0 passes through both: {message}"
        ) from None
    a, b = rel.curve()
    name = relationship.value
    setup = load_setup(profile, [f"{name}.a={a!r}", f"{name}.b={b!r}"])
    table = frames_to_avoidance(build_pipeline(setup, relationship, None), (10, 20, 30, 50, 100))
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


def writable_profile(setup: "Setup", option: str = "--profile") -> Path:
    """The profile file to write into: never one shipped with avoidctl (``option``: the
    option that names the profile, for the message)."""
    from avoidctl.config import library

    path = setup.loaded.path.resolve()
    if path.is_relative_to(library.packaged_dir("personalities").resolve()):
        raise usage_error(
            f"{path} is a profile shipped with avoidctl: copy it first with "
            f"`avoidctl profiles new NAME` and give {option} NAME"
        )
    return setup.loaded.path


def _write_curve(setup: "Setup", name: str, a: float, b: float, anchors: list[Any]) -> None:
    """a and b into the profile; a relationship given by anchors gets the two points as
    its anchors (the same curve), so that no line of the file, nor its comment, is lost."""
    from avoidctl.config.profile_edit import edit_profile

    path = writable_profile(setup)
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
