"""What the myCobot 280's answers say about it, each as a Finding with its fix: the
angles (none, an old firmware's fixed ones, a joint beyond the 280's range), whether the
servos answer, their temperatures and the error information. Pure: the adapter
(devices/arm.py) asks, these judge."""

from __future__ import annotations

from collections.abc import Callable

from avoidctl.devices import atom
from avoidctl.devices.health import Finding

M5_SCREEN = "the M5's screen must be on Transponder -> USB UART, and stay there while avoidctl runs"
FLASH = "flash the latest Atom firmware with myStudio"
SWITCH_OFF_AND_ON = "switch the arm off and on to clear it"


def angles_finding(payload: bytes) -> tuple[Finding, list[float] | None]:
    """get_angles' reply judged: no angles, an old firmware's fixed ones, a joint beyond
    the 280's range (pymycobot's robot_info), or fine; with the angles when there are any."""
    from pymycobot.robot_info import RobotLimit

    if len(payload) < 12:
        return Finding("angles", False, "get_angles gave no angles", M5_SCREEN), None
    angles = atom.decode_angles(payload)
    shown = "[" + ", ".join(f"{a:g}" for a in angles) + "]"
    if all(abs(a) > 180 for a in angles):  # the fixed 180.08 ... of old firmware
        return Finding("angles", False, f"get_angles gave {shown}: not joint angles", FLASH), None
    limits = RobotLimit.robot_limit["MyCobot280"]
    ranges = zip(limits["angles_min"], limits["angles_max"], strict=True)
    for j, (angle, (lo, hi)) in enumerate(zip(angles, ranges, strict=True), 1):
        if not lo <= angle <= hi:
            return Finding(
                "angles",
                False,
                f"J{j} is at {angle:g} deg, outside the 280's range [{lo:g}, {hi:g}]",
                f"move joint J{j} by hand into [{lo:g}, {hi:g}] with the arm switched "
                "off, then start again",
            ), angles
    return Finding("angles", True, f"{shown} deg, inside the 280's ranges"), angles


def temperature_finding(payload: bytes | None, limit: float) -> Finding:
    """The servos' temperatures against the profile's robot.max_servo_temp_c."""
    if not payload:
        return Finding("temperature", True, "not answered by this firmware")
    hottest = max(range(len(payload)), key=payload.__getitem__)
    if payload[hottest] > limit:
        return Finding(
            "temperature",
            False,
            f"servo J{hottest + 1} is at {payload[hottest]} degC, above the profile's "
            f"robot.max_servo_temp_c of {limit:g}",
            "let it cool with the arm switched off, then lower the load or the speeds",
        )
    return Finding("temperature", True, f"{span(payload, 1, 'degC')} (limit {limit:g})")


def span(values: bytes | None, scale: float, unit: str) -> str:
    """Six servo readings as their range, e.g. '7.7-7.8 V'."""
    if not values:
        return "not answered by this firmware"
    lo, hi = min(values) * scale, max(values) * scale
    return f"{lo:g} {unit}" if lo == hi else f"{lo:g}-{hi:g} {unit}"


def error_finding(payload: bytes | None) -> Finding:
    """get_error_information: 0 none; a joint beyond its limit or collision protection
    stops the arm; the kinematics codes concern coordinate moves, which avoidctl never
    sends, so they are only said."""
    if payload is None:
        return Finding("errors", True, "not answered by this firmware")
    code = payload[-1] if payload else 0
    meaning = atom.ERROR_CODES.get(code, f"error {code}")
    if code == 0:
        return Finding("errors", True, "none")
    if code >= 32 and code in atom.ERROR_CODES:
        return Finding("errors", True, f"{code}: {meaning} (not avoidctl's: it moves joints)")
    fix = SWITCH_OFF_AND_ON
    if code <= 6:
        fix = f"move joint J{code} by hand back into its range with the arm switched off"
    elif code in atom.ERROR_CODES:
        fix = f"free the arm from what it ran into, then {SWITCH_OFF_AND_ON}"
    return Finding("errors", False, f"the arm reports error {code}: {meaning}", fix)


def servos_finding(
    ask: Callable[[int], bytes | None], request: Callable[[int, int], bytes]
) -> Finding:
    """Whether all six servos answer the Atom (``ask``: a query a firmware may not have;
    ``request``: one it has), and if not, which one (its cable)."""
    connected = ask(atom.IS_ALL_SERVO_ENABLE)
    if connected is None:
        return Finding("servos", True, "not answered by this firmware")
    if connected[:1] == b"\x01":
        return Finding("servos", True, "all six connected")
    for joint in range(1, 7):
        if request(atom.IS_SERVO_ENABLE, joint)[-1:] == b"\x00":
            return Finding(
                "servos",
                False,
                f"servo J{joint} does not answer the Atom",
                f"check J{joint}'s cable (each servo is chained to the next) and the arm's supply",
            )
    return Finding("servos", False, "a servo does not answer the Atom", SWITCH_OFF_AND_ON)
