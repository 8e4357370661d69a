"""The avoidctl app assembled: the root command, its groups and top-level commands, in the
order `avoidctl --help` lists them, and main(), which turns a user's mistake into exit 2."""

import errno
import sys
from typing import Annotated

import typer

from avoidctl.cli.calibrate import calibrate_app
from avoidctl.cli.doctor import doctor
from avoidctl.cli.export import export
from avoidctl.cli.fit import fit
from avoidctl.cli.help_format import PlainHelpGroup
from avoidctl.cli.motions import motions_app
from avoidctl.cli.options import with_optional_values
from avoidctl.cli.people import people_app
from avoidctl.cli.profiles import profiles_app
from avoidctl.cli.replay import replay
from avoidctl.cli.run import run
from avoidctl.cli.sim import sim_app
from avoidctl.cli.study import study_app
from avoidctl.cli.sweep import sweep

app = typer.Typer(
    help=(
        "Run a myCobot 280 that endures, then avoids, a hand coming too close "
        "(accumulated dislike s_t = a*exp(b*d_t) + c*s_{t-1}, 10 fps)."
    ),
    cls=PlainHelpGroup,
    no_args_is_help=True,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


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


# `avoidctl --help` lists the commands, then the groups, each in the order registered here.
app.command(short_help="Replay a recorded distance log, no hardware.")(replay)
app.command(short_help="Run the robot live at 10 fps.")(run)
app.command(short_help="Replay logs over a grid of profile values.")(sweep)
app.command(short_help="Export a frame log as MCAP (ROS 2) or CSV.")(export)
app.command(short_help="Fit profile values to people's trials.")(fit)
app.command(short_help="Check sensor, arm, calibration and profile before a run.")(doctor)
app.add_typer(profiles_app, name="profiles", short_help="List, show, check and create profiles.")
app.add_typer(motions_app, name="motions")
app.add_typer(sim_app, name="sim", short_help="Virtual devices that speak the real protocols.")
app.add_typer(
    calibrate_app, name="calibrate", short_help="Calibrate the sensor and pose, fit curves."
)
app.add_typer(study_app, name="study", short_help="Run a user study end to end.")
app.add_typer(people_app, name="people", short_help="The long-term strain kept per person.")


OUTPUT_ERRORS = (errno.ENOSPC, errno.EFBIG, errno.EIO)


def main() -> None:
    """Console entry point: a user's mistake is a message and exit 2, never a traceback."""
    from avoidctl.errors import InputError, drop_stdout

    try:
        app(args=with_optional_values(sys.argv[1:]))
    except InputError as exc:
        print(f"avoidctl: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:
        if exc.errno not in OUTPUT_ERRORS:
            raise
        drop_stdout()
        print(f"avoidctl: error: cannot write the output: {exc.strerror}", file=sys.stderr)
        sys.exit(1)
