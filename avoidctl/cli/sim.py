"""`avoidctl sim`: a virtual Arduino or myCobot 280, or the real sketches on a simulated
ATmega328P, served on a pseudo-terminal, so that `avoidctl run` can be tried with no
hardware."""

from pathlib import Path
from typing import Annotated, Any

import typer

sim_app = typer.Typer(
    help="Virtual devices on pseudo-terminals that speak the real wire protocols.",
    no_args_is_help=True,
)


# What the sensors see: a built-in scene or a distance log (scenes.load_scene).
Scenario = Annotated[
    str,
    typer.Option(
        metavar="approach|side|CSV",
        help="'approach' (walk in, hold at 30 cm, then 10 cm, leave), 'side' (a hand comes "
        "in from sensor 1's side, stops at 25 cm, then 10 cm) or a distance-log CSV.",
    ),
]


@sim_app.command("arduino", short_help="Serve a virtual Arduino + HC-SR04(s) on a pty.")
def sim_arduino(
    scenario: Scenario = "approach",
    sensors: Annotated[
        int,
        typer.Option(
            min=1,
            max=4,
            help="HC-SR04s on the Arduino: above 1, a line of comma-separated values per "
            "frame, as firmware/hcsr04_multi prints (the profile's sensors.count).",
        ),
    ] = 1,
    noise: Annotated[
        bool, typer.Option(help="HC-SR04-like jitter, dropouts, 0 cm and ~3300 cm spikes.")
    ] = False,
    fault: Annotated[
        str | None,
        typer.Option(
            metavar="silent-after:S|garbage|count:N",
            help="Fail as a real one does: nothing S seconds after it starts (a crashed sketch, a "
            "loose wire), bytes that are no reading (a wrong baud), or N values a line (a "
            "sketch for another number of sensors).",
        ),
    ] = None,
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
) -> None:
    """Serve a virtual Arduino + HC-SR04 on a pseudo-terminal until stopped (Ctrl-C)."""
    from avoidctl.devices.virtual.arduino import VirtualArduino, apply_fault
    from avoidctl.devices.virtual.scenes import load_scene

    scene = load_scene(scenario, sensors)
    device = VirtualArduino(scene, sensors=sensors, noise=noise, link=link)
    if fault is not None:
        apply_fault(device, fault)
    device.start()
    _serve(device, f"virtual Arduino on {device.path}  (avoidctl run --sensor {device.path} ...)")


@sim_app.command("firmware", short_help="Run a real sketch on a simulated ATmega328P, on a pty.")
def sim_firmware(
    sketch: Annotated[
        str,
        typer.Option(
            metavar="hcsr04|hcsr04_multi|hcsr04_ir",
            help="The sketch of firmware/ to run, with its sensors wired as its comment says.",
        ),
    ] = "hcsr04",
    scenario: Scenario = "approach",
    sensors: Annotated[
        int | None,
        typer.Option(
            min=1,
            max=4,
            help="hcsr04_multi's SENSOR_COUNT, built in (3 as shipped; the profile's "
            "sensors.count).",
        ),
    ] = None,
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
) -> None:
    """Run a sketch of firmware/ on a simulated ATmega328P (simavr, 16 MHz, in real time)
    with simulated HC-SR04s seeing the scenario (hcsr04_ir's Sharp sees what its HC-SR04
    sees), its serial port on a pseudo-terminal, until stopped (Ctrl-C). The sketch and
    the harness are built by firmware/build.sh on first use and kept in the user cache
    folder."""
    from avoidctl.devices.virtual.firmware import Firmware, Sketch, build
    from avoidctl.devices.virtual.scenes import load_scene

    chosen = Sketch.named(sketch, sensors)
    scene = load_scene(scenario, len(chosen.sonars))
    device = Firmware(build(chosen), link=link).start()
    device.play(scene)
    _serve(
        device,
        f"{chosen.name} on a simulated ATmega328P on {device.path}  "
        f"(avoidctl run --sensor {device.path} ...)",
    )


@sim_app.command("mycobot", short_help="Serve a virtual myCobot 280 on a pty.")
def sim_mycobot(
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
    start_pose: Annotated[
        str | None,
        typer.Option(metavar="J1,...,J6", help="Where the joints stand at start, degrees."),
    ] = None,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            metavar="FAULT",
            help="Fail as a real 280 does (repeatable): empty-angles (the M5 off its "
            "Transponder screen), minus-one (not powered: answers nothing), stale-firmware "
            "(the fixed 180.08 angles), out-of-range (J1 at 178), silent-after:S, "
            "servo-hot[:S] (J2 at 72 degC after S s, 10 by default), busy (the port held).",
        ),
    ] = None,
) -> None:
    """Serve a virtual myCobot 280 (Atom protocol, as pymycobot speaks it) until stopped."""
    from avoidctl.devices.virtual.mycobot import VirtualMyCobot, apply_fault

    angles = None if start_pose is None else _pose(start_pose)
    device = VirtualMyCobot(angles=angles, link=link).start()
    try:
        with device.lock:
            for spec in fault or []:
                apply_fault(device, spec)
    except BaseException:
        device.stop()
        raise
    faults = f"; faults: {', '.join(fault)}" if fault else ""
    _serve(
        device,
        f"virtual myCobot 280 on {device.path}{faults}  (avoidctl run --arm {device.path} ...)",
    )


def _pose(text: str) -> list[float]:
    """--start-pose's six angles; anything else is the user's to fix."""
    from avoidctl.errors import InputError, Problem

    try:
        angles = [float(v) for v in text.split(",")]
    except ValueError:
        angles = []
    if len(angles) != 6 or not all(-360 < a < 360 for a in angles):
        raise InputError(
            Problem(f"{text!r}: give six angles in degrees, J1,...,J6", field="--start-pose")
        )
    return angles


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
