"""The arm with its servos released for hand-guiding (`calibrate pose`, `motions record`):
only after a warning and a confirmation, and always held again, whatever ends it."""

import contextlib
import sys
from collections.abc import Iterator
from typing import Any

from avoidctl.cli.options import usage_error


class Interrupted(Exception):
    """A stop signal while the servos are released: they are held again, nothing is
    written, and the command ends with status 128 + the signal's number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


# a closed terminal (SIGHUP) or a SIGTERM must not leave the arm limp any more than Ctrl-C
RELEASE_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")


class _Guard:
    """The signal handler while the servos are released: the first signal interrupts
    the block; once the servos are being held again, signals are only noted, so that
    nothing can cut the hold short."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.armed = True

    def __call__(self, signum: int, _frame: object) -> None:
        self.signum = self.signum or signum
        if self.armed:
            self.armed = False
            raise Interrupted(signum)


@contextlib.contextmanager
def released_arm(port: str, baud: int, yes: bool, what: str) -> Iterator[Any]:
    """The arm with its servos released for hand-guiding, after a warning and a
    confirmation; the servos are held again however the block ends, a stop signal
    (SIGINT, SIGTERM, SIGHUP, SIGQUIT) included, which then ends the command with
    128 + its number."""
    import signal

    from avoidctl.devices.arm import ArmFault, ArmLost, MyCobotArm

    print(
        f"WARNING: to {what}, the servos will be released and the arm will go limp. "
        "Hold the arm now so that it cannot fall.",
        flush=True,
    )
    if not yes:
        print("Type yes and Enter to release the servos: ", end="", flush=True)
        if sys.stdin.readline().strip().lower() not in ("y", "yes"):
            raise usage_error("not confirmed: the servos were not released and nothing was changed")
    arm = MyCobotArm(port, baud)
    arm.open()
    guard = _Guard()
    previous = {}
    try:
        for name in RELEASE_SIGNALS:
            if hasattr(signal, name):  # not all of them exist on Windows
                previous[signal.Signals[name]] = signal.signal(signal.Signals[name], guard)
        arm.connect()
        try:
            arm.release()
            yield arm
        finally:
            guard.armed = False
            arm.hold()
            with contextlib.suppress(OSError):  # a terminal gone with SIGHUP
                print("servos held again", flush=True)
        if guard.signum is not None:  # it came while the servos were being held again
            raise Interrupted(guard.signum)
    except Interrupted as exc:
        with contextlib.suppress(OSError):
            print(
                f"avoidctl: interrupted by {signal.Signals(exc.signum).name}: the servos are "
                "held, nothing was written",
                file=sys.stderr,
                flush=True,
            )
        raise SystemExit(128 + exc.signum) from None
    except (ArmLost, ArmFault) as exc:  # found unfit on connect, or lost on the way
        with contextlib.suppress(OSError):
            print(f"avoidctl: the arm cannot be used: {exc}", file=sys.stderr, flush=True)
        raise SystemExit(4) from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        arm.close()
