"""``avoidctl doctor``: everything a first run on real hardware depends on, checked in
one go before anyone stands in front of the robot, each as a ``Finding`` with what to do.

The USB ports that look like an Arduino or a myCobot's M5, the sensor (its lines parse,
hold as many values as the profile declares, and come at least as fast as the 10 fps
loop reads them), the arm (every health item its adapter knows), the calibration the
run would apply, the profile, and which optional extras are installed. Nothing moves:
the arm is only asked, never sent a target.
"""

from __future__ import annotations

import contextlib
import importlib.util
import time
from dataclasses import dataclass
from typing import Any

from avoidctl.config.pipeline import Pipeline
from avoidctl.config.profile import Robot
from avoidctl.config.sensors import fusion_of
from avoidctl.devices.health import Finding
from avoidctl.devices.sensor import Sensor
from avoidctl.errors import EXTRAS, InputError
from avoidctl.live.setup import RunOptions, calibrated, open_sensor, ports
from avoidctl.step.rate import FPS

# USB vendor:product of the boards a setup has (None: any product of the vendor)
BOARDS = {
    (0x2341, None): "an Arduino",
    (0x2A03, None): "an Arduino",
    (0x1A86, 0x7523): "a CH340 (many UNO clones)",
    (0x10C4, 0xEA60): "a CP2104 (the myCobot 280 M5's M5 Basic)",
    (0x1A86, 0x55D4): "a CH9102 (a newer M5 board)",
}
RATE_WINDOW_S = 1.5


@dataclass
class Report:
    findings: list[Finding]

    @property
    def ok(self) -> bool:
        return all(f.ok for f in self.findings)

    def as_json(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "checks": [
                {"check": f.check, "ok": f.ok, "result": f.result, "fix": f.fix}
                for f in self.findings
            ],
        }


def examine(pipeline: Pipeline, options: RunOptions) -> Report:
    """Every check, in the order a maker fixes things: boards, sensor, arm, then files."""
    findings = [] if options.sim else [usb_boards(required=options.sensor is None)]
    sims: list[Any] = []
    try:
        try:
            sensor_port, serial_number, arm_port = ports(pipeline, options, sims)
        except InputError as exc:  # none found on USB, or one port given for both
            findings.append(_split("sensor", exc.problems[0].message))
            sensor_port, serial_number, arm_port = None, None, options.arm
        if sensor_port is not None:
            findings += sensor_checks(pipeline, options, sensor_port, serial_number)
        findings += arm_checks(arm_port, options.arm_baud, pipeline.setup.loaded.profile.robot)
    finally:
        for sim in sims:
            sim.stop()
    findings.append(
        Finding("profile", True, f"{pipeline.setup.loaded.profile.name} validates, its motions too")
    )
    findings += extras()
    return Report(findings)


def usb_boards(required: bool) -> Finding:
    """The USB serial ports whose IDs are an Arduino's or an M5's; none is a fault only
    when the sensor is to be found by USB (``required``: no --sensor)."""
    from serial.tools import list_ports

    found = []
    for port in list_ports.comports():
        kind = BOARDS.get((port.vid, port.pid)) or BOARDS.get((port.vid, None))
        if kind is not None:
            found.append(f"{port.device}: {kind}")
    if not found and not required:
        return Finding("USB boards", True, "none on USB (the ports given are used)")
    if not found:
        return Finding(
            "USB boards",
            False,
            "no Arduino or M5 on USB",
            "plug them in (a data cable, not a charging one); on the 280 Pi the arm is "
            "/dev/ttyAMA0, not USB",
        )
    return Finding("USB boards", True, "; ".join(found))


def sensor_checks(
    pipeline: Pipeline, options: RunOptions, port: str, serial_number: str | None
) -> list[Finding]:
    """The sensor's first lines against the profile, its line rate, and the calibration a
    run would apply to it."""
    fusion = fusion_of(pipeline.setup.loaded.profile.sensors)
    try:
        sensor = open_sensor(options, port, serial_number, fusion)
    except InputError as exc:
        return [_split("sensor", exc.problems[0].message)]
    try:
        first = sensor.first_contact(pipeline.setup.loaded.profile.sensor.lost_after_s)
        findings = [first]
        if first.ok and isinstance(sensor, Sensor):
            findings.append(line_rate(sensor))
    finally:
        sensor.close()
    try:
        _, active = calibrated(pipeline, options, port, serial_number)
    except InputError as exc:
        findings.append(
            Finding("calibration", False, str(exc).splitlines()[0], "avoidctl calibrate sensor")
        )
    else:
        from avoidctl.config.calibration import describe

        fix = "" if active else "avoidctl calibrate sensor, for distances true to the cm"
        findings.append(Finding("calibration", True, describe(active), fix))
    return findings


def line_rate(sensor: Sensor) -> Finding:
    """Lines a second over RATE_WINDOW_S: below the loop's rate, frames go without one."""
    stats = sensor.reader.stats
    before, started = stats.lines, time.monotonic()
    while time.monotonic() - started < RATE_WINDOW_S:
        sensor.lines()
        time.sleep(0.02)
    rate = (stats.lines - before) / (time.monotonic() - started)
    result = f"{rate:.1f} lines a second"
    if rate < FPS:
        return Finding(
            "sensor rate",
            False,
            f"{result}, fewer than the loop's {FPS} frames: frames go without a reading",
            "check the sketch's PING_PERIOD_MS (60 ms in firmware/hcsr04) and its baud",
        )
    return Finding("sensor rate", True, f"{result} for the loop's {FPS} frames")


def arm_checks(port: str, baud: int, robot: Robot) -> list[Finding]:
    """What the arm's adapter finds on connect, without moving it, against the profile's
    limits (its servo temperature), as a run would."""
    if port == "none":
        return [Finding("arm", True, "--arm none: no arm checked")]
    from avoidctl.devices.arm import ArmLost, MyCobotArm

    arm = MyCobotArm(port, baud, max_servo_temp_c=robot.max_servo_temp_c)
    try:
        arm.open()
        return arm.health(powered=False)
    except InputError as exc:
        return [_split("arm", exc.problems[0].message)]
    except ArmLost as exc:
        return [_split("arm", str(exc))]
    finally:
        with contextlib.suppress(Exception):
            arm.close()


def extras() -> list[Finding]:
    """Which optional extras are installed (missing is no fault: a feature not there)."""
    out = []
    for extra, (modules, needs) in EXTRAS.items():
        missing = [m for m in modules if not _installed(m)]
        result = f"{'not installed' if missing else 'installed'} ({needs})"
        fix = f"pip install 'avoidctl[{extra}]'" if missing else ""
        out.append(Finding(f"extra {extra}", True, result, fix))
    return out


def _installed(module: str) -> bool:
    """Whether ``module`` can be imported, without importing it (a module set to None in
    ``sys.modules`` cannot: find_spec raises for it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except ValueError:
        return False


def _split(check: str, message: str) -> Finding:
    """A failure from an error message of the form "what is wrong; what to do"."""
    result, _, fix = message.partition("; ")
    return Finding(check, False, result, fix)
