"""`avoidctl doctor`: the sensor, the arm, the calibration, the profile and the extras
checked before a first run, as a table of what to do (avoidctl.live.doctor)."""

import json
from typing import Annotated

import typer

from avoidctl.cli.options import (
    ProfileOpt,
    RunArmBaudOpt,
    RunArmOpt,
    RunSensorOpt,
    SensorBaudOpt,
    build_pipeline,
    console,
    load_setup,
)
from avoidctl.step.names import PI_ARM_PORT


def doctor(
    profile: ProfileOpt = "default",
    sensor: RunSensorOpt = None,
    sensor_baud: SensorBaudOpt = 115200,
    arm: RunArmOpt = None,
    arm_baud: RunArmBaudOpt = 1_000_000,
    calibration: Annotated[
        str | None,
        typer.Option(help="Calibration file to check; default: the one saved for the sensor."),
    ] = None,
    sim: Annotated[
        bool, typer.Option("--sim", help="Check the virtual Arduino and myCobot instead.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="The checks as JSON.")] = False,
) -> None:
    """Check everything a run needs, moving nothing: the USB boards, the sensor's lines
    (they parse, as many values as the profile declares, fast enough for 10 fps), the
    arm's health (power, firmware, angles in range, servos, temperatures, the port free),
    the calibration a run would apply, the profile, and the optional extras.

    Prints check | result | what to do; exit 0 when every check passes, 1 otherwise."""
    from avoidctl.devices.health import Finding
    from avoidctl.errors import InputError
    from avoidctl.live.doctor import Report, examine
    from avoidctl.live.setup import RunOptions

    options = RunOptions(
        sensor=sensor,
        sensor_baud=sensor_baud,
        arm=arm or PI_ARM_PORT,
        arm_baud=arm_baud,
        sim=sim,
        calibration=calibration,
    )
    try:
        pipeline = build_pipeline(load_setup(profile, None), None, None)
    except InputError as exc:
        problems = [str(p) for p in exc.problems]
        fix = f"avoidctl profiles validate {profile}"
        report = Report([Finding("profile", False, "; ".join(problems), fix)])
    else:
        report = examine(pipeline, options)
    if as_json:
        print(json.dumps(report.as_json(), indent=2))
    else:
        from rich.table import Table

        table = Table("", "check", "result", "what to do", show_lines=True)
        for f in report.findings:
            mark = "[green]ok[/]" if f.ok else "[bold red]FAIL[/]"
            fix = f.fix if not f.ok or not f.fix else f"[dim](optional) {f.fix}[/]"
            table.add_row(mark, f.check, f.result, fix)
        console().print(table)
        failed = [f.check for f in report.findings if not f.ok]
        console().print("all checks passed" if not failed else f"failed: {', '.join(failed)}")
    raise typer.Exit(0 if report.ok else 1)
