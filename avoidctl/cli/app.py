"""The avoidctl app assembled: the root command, its groups and top-level commands, in the
order `avoidctl --help` lists them, and main(), which turns a user's mistake into exit 2.

A command line builds only what it runs: typer makes every parameter of every command it
is given before it parses anything (some 200 of them, three inspections of each of the
34 functions), so `avoidctl replay LOG` is given the replay command alone, and the root's
own help the commands' names and one-line helps alone. The whole app (``app``) is for
what needs every command: shell completion, a command that is not one of them (to say
which it might be), the site's command reference and the tests.
"""

import errno
import importlib
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup

from avoidctl.cli.help_format import PlainHelpGroup
from avoidctl.cli.options import with_optional_values


@dataclass(frozen=True)
class Entry:
    """A command (``group``: a group of them) of the root, where its function or typer lives."""

    name: str
    module: str
    attribute: str
    short_help: str
    group: bool = False

    def add_to(self, app: typer.Typer) -> None:
        made = getattr(importlib.import_module(self.module), self.attribute)
        if self.group:
            app.add_typer(made, name=self.name, short_help=self.short_help)
        else:
            app.command(short_help=self.short_help)(made)


# `avoidctl --help` lists the commands, then the groups, each in this order.
ENTRIES = (
    Entry(
        "replay", "avoidctl.cli.replay", "replay", "Replay a recorded distance log, no hardware."
    ),
    Entry("run", "avoidctl.cli.run", "run", "Run the robot live at 10 fps."),
    Entry("sweep", "avoidctl.cli.sweep", "sweep", "Replay logs over a grid of profile values."),
    Entry("export", "avoidctl.cli.export", "export", "Export a frame log as MCAP (ROS 2) or CSV."),
    Entry("fit", "avoidctl.cli.fit", "fit", "Fit profile values to people's trials."),
    Entry(
        "doctor",
        "avoidctl.cli.doctor",
        "doctor",
        "Check sensor, arm, calibration and profile before a run.",
    ),
    Entry(
        "profiles",
        "avoidctl.cli.profiles",
        "profiles_app",
        "List, show, check and create profiles.",
        group=True,
    ),
    Entry(
        "motions",
        "avoidctl.cli.motions",
        "motions_app",
        "List, show, check and preview motion files.",
        group=True,
    ),
    Entry(
        "sim",
        "avoidctl.cli.sim",
        "sim_app",
        "Virtual devices that speak the real protocols.",
        group=True,
    ),
    Entry(
        "calibrate",
        "avoidctl.cli.calibrate",
        "calibrate_app",
        "Calibrate the sensor and pose, fit curves.",
        group=True,
    ),
    Entry("study", "avoidctl.cli.study", "study_app", "Run a user study end to end.", group=True),
    Entry(
        "people",
        "avoidctl.cli.people",
        "people_app",
        "The long-term strain kept per person.",
        group=True,
    ),
)
NAMES = {entry.name: entry for entry in ENTRIES}


def _version(show: bool) -> None:
    if show:
        from avoidctl import __version__

        print(f"avoidctl {__version__}")
        raise typer.Exit()


def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """Run a myCobot 280 that endures, then avoids, a hand coming too close."""


def built(entries: tuple[Entry, ...]) -> typer.Typer:
    """The root with ``entries`` under it."""
    made = typer.Typer(
        help=(
            "Run a myCobot 280 that endures, then avoids, a hand coming too close "
            "(accumulated dislike s_t = a*exp(b*d_t) + c*s_{t-1}, 10 fps)."
        ),
        cls=PlainHelpGroup,
        no_args_is_help=True,
        rich_markup_mode=None,
        context_settings={"help_option_names": ["-h", "--help"]},
    )
    made.callback()(_root)
    for entry in entries:
        entry.add_to(made)
    return made


def listing() -> TyperGroup:
    """The root as its own help shows it: each command a name and its one-line help, not
    built (for `avoidctl`, `--help`, `--version` and installing completion)."""
    root = typer.main.get_command(built(()))
    assert isinstance(root, TyperGroup)
    for entry in ENTRIES:
        root.add_command(TyperCommand(entry.name, short_help=entry.short_help))
    return root


def __getattr__(name: str) -> typer.Typer:
    """``app``: every command, built when asked for."""
    if name != "app":
        raise AttributeError(name)
    globals()["app"] = whole = built(ENTRIES)
    return whole


def _command(argv: list[str]) -> Callable[..., Any]:
    """What ``argv`` runs: the one command it names, the root's listing when it names none,
    else (completion, a name that is none of them) the whole app."""
    completing = any(k.startswith("_") and k.endswith("_COMPLETE") for k in os.environ)
    if completing or (argv and not argv[0].startswith("-") and argv[0] not in NAMES):
        return __getattr__("app")
    if argv and argv[0] in NAMES:
        return built((NAMES[argv[0]],))
    return listing()


OUTPUT_ERRORS = (errno.ENOSPC, errno.EFBIG, errno.EIO)


def main() -> None:
    """Console entry point: a user's mistake is a message and exit 2, never a traceback."""
    from avoidctl.errors import InputError, drop_stdout

    try:
        argv = with_optional_values(sys.argv[1:])
        _command(argv)(args=argv)
    except InputError as exc:
        print(f"avoidctl: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except OSError as exc:
        if exc.errno not in OUTPUT_ERRORS:
            raise
        drop_stdout()
        print(f"avoidctl: error: cannot write the output: {exc.strerror}", file=sys.stderr)
        sys.exit(1)
