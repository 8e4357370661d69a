"""`avoidctl sim`: a virtual Arduino or myCobot 280 served on a pseudo-terminal, so that
`avoidctl run` can be tried with no hardware."""

from pathlib import Path
from typing import Annotated, Any

import typer

sim_app = typer.Typer(
    help="Virtual devices on pseudo-terminals that speak the real wire protocols.",
    no_args_is_help=True,
)


@sim_app.command("arduino", short_help="Serve a virtual Arduino + HC-SR04(s) on a pty.")
def sim_arduino(
    scenario: Annotated[
        str,
        typer.Option(
            metavar="approach|side|CSV",
            help="'approach' (walk in, hold at 30 cm, then 10 cm, leave), 'side' (a hand comes "
            "in from sensor 1's side, stops at 25 cm, then 10 cm) or a distance-log CSV.",
        ),
    ] = "approach",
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
            help="Fail as a real one does: nothing after S seconds (a crashed sketch, a "
            "loose wire), bytes that are no reading (a wrong baud), or N values a line (a "
            "sketch for another number of sensors).",
        ),
    ] = None,
    link: Annotated[
        Path | None, typer.Option(help="Also reachable at this path (a symlink).")
    ] = None,
) -> None:
    """Serve a virtual Arduino + HC-SR04 on a pseudo-terminal until stopped (Ctrl-C)."""
    from avoidctl.cli.options import usage_error
    from avoidctl.devices.virtual.arduino import VirtualArduino
    from avoidctl.devices.virtual.scenes import load_scene

    scene = load_scene(scenario, sensors)
    device = VirtualArduino(scene, sensors=sensors, noise=noise, link=link)
    if fault is not None:
        try:
            device.fault(fault)
        except ValueError as exc:
            raise usage_error(f"--fault: {exc}") from None
    device.start()
    _serve(device, f"virtual Arduino on {device.path}  (avoidctl run --sensor {device.path} ...)")


@sim_app.command("mycobot", short_help="Serve a virtual myCobot 280 on a pty.")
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
