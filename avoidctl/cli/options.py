"""What more than one command shares: the option types (one flag, one help text, one
metavar and one shell completion, everywhere), and the small helpers that load a profile,
build the pipeline and report a user's mistake. (The root group that keeps Python types
out of every command's help: avoidctl.cli.help_format.)"""

import difflib
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from avoidctl.step.names import (
    FOXGLOVE_ADDRESS,
    MAX_AUDIENCE,
    Dominance,
    RelationshipChoice,
    RelationshipName,
)

if TYPE_CHECKING:
    from avoidctl.config.library import Kind
    from avoidctl.config.pipeline import Pipeline, Setup

E = TypeVar("E", bound=StrEnum)


def choice_option(kind: type[E], *names: str, help: str) -> Any:
    """An option taking one of ``kind``'s values, in any case (`Friend`, `HIGH`), shown as
    ``a|b|c``; a text that is none of them is named with the closest value. The shell
    completes the values, in any case too (typer completes an enum's values itself)."""
    values = [member.value for member in kind]

    def parse(text: str | E) -> E:
        if isinstance(text, kind):
            return text
        for member in kind:
            if member.value.casefold() == str(text).casefold():
                return member
        close = difflib.get_close_matches(str(text).casefold(), values, n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise typer.BadParameter(f"{text!r} is not one of {', '.join(values)}{hint}")

    return typer.Option(
        *names, parser=parse, metavar="|".join(values), case_sensitive=False, help=help
    )


def relationship_option(*names: str, help: str) -> Any:
    """An option taking a relationship by name, in any case (`Friend`), or by closeness, a
    number in [0, 1] on the profile's scale (`0.5`: between acquaintance and friend by
    default); a text that is neither is named with the closest name, and a number
    outside [0, 1] is said to be. The shell completes the names (see ``_plain``)."""
    values = [member.value for member in RelationshipName]

    def parse(text: str | RelationshipChoice) -> RelationshipChoice:
        if isinstance(text, RelationshipChoice):
            return text
        for member in RelationshipName:
            if member.value.casefold() == text.strip().casefold():
                return RelationshipChoice(name=member)
        try:
            number = float(text)
        except ValueError:
            close = difflib.get_close_matches(text.casefold(), values, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise typer.BadParameter(
                f"{text!r} is not one of {', '.join(values)}, nor a closeness in [0, 1]{hint}"
            ) from None
        try:
            return RelationshipChoice(closeness=number)
        except ValueError:
            raise typer.BadParameter(
                f"closeness {text} is outside [0, 1] (0 the stranger's end of the scale, "
                "1 the partner's)"
            ) from None

    return typer.Option(*names, parser=parse, metavar=RELATIONSHIP_METAVAR, help=help)


RELATIONSHIP_METAVAR = "|".join([*(r.value for r in RelationshipName), "0..1"])


def complete_relationship(ctx: Any, param: Any, incomplete: str) -> list[Any]:
    """The names, in any case (typer's own ``autocompletion`` matches case-sensitively)."""
    from click.shell_completion import CompletionItem

    return [
        CompletionItem(r.value)
        for r in RelationshipName
        if r.value.startswith(incomplete.casefold())
    ]


def _names(kind: "Kind") -> list[str]:
    """The names `profiles list` / `motions list` give: imported here, on a completion
    request, so that neither `--help` nor a command pays for it."""
    from avoidctl.config import library

    return [entry.name for entry in library.entries(kind)]


def complete_profile(incomplete: str) -> list[str]:
    """Profile names for the shell; a path is left to the shell's own file completion."""
    return [name for name in _names("personalities") if name.startswith(incomplete)]


def complete_profiles(incomplete: str) -> list[str]:
    """The last name of a comma-separated list of profiles (``--compare-profiles``)."""
    given, comma, last = incomplete.rpartition(",")
    return [given + comma + name for name in _names("personalities") if name.startswith(last)]


def complete_motion(incomplete: str) -> list[str]:
    """Motion names for the shell, as `motions list` gives them."""
    return [name for name in _names("motions") if name.startswith(incomplete)]


PROFILE_HELP = (
    "Profile name (looked up in ./personalities, the config dir, then the shipped ones) or a "
    "YAML path."
)


def profile_option(help: str = PROFILE_HELP) -> Any:
    """``--profile/-p``: the flag, metavar and completion every command shares; `replay`
    gives its own help (its default is the run's own profile)."""
    return typer.Option(
        "--profile", "-p", metavar="NAME|PATH", autocompletion=complete_profile, help=help
    )


ProfileOpt = Annotated[str, profile_option()]
ProfileArg = Annotated[
    str,
    typer.Argument(metavar="NAME", autocompletion=complete_profile, help="Profile name or path."),
]
MotionArg = Annotated[
    str,
    typer.Argument(metavar="NAME", autocompletion=complete_motion, help="Motion name or path."),
]
RelOpt = Annotated[
    RelationshipChoice | None,
    relationship_option(
        "--relationship",
        "-r",
        help="Who approaches: a name, or a closeness from 0 (stranger) to 1 (partner), "
        "e.g. 0.5; default: the profile's own `relationship`.",
    ),
]
DomOpt = Annotated[
    Dominance | None,
    choice_option(
        Dominance,
        "--dominance",
        "-d",
        help="The robot's Dominance; default: the profile's own `dominance`.",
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
WorkersOpt = Annotated[
    int | None,
    typer.Option(
        "--workers",
        metavar="N",
        min=1,
        help="Processes on this machine. Default: one per core available, used only "
        "when the work is long enough to gain more than the second they take to start. "
        "The output is the same however many.",
    ),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        metavar="ADDRESS",
        help="Run on a Dask cluster through its scheduler, e.g. tcp://HOST:8786, however "
        "small the work (default: $DASK_SCHEDULER_ADDRESS unless --workers is given; needs "
        "avoidctl[cluster]).",
    ),
]
RunAudienceOpt = Annotated[
    str | None,
    typer.Option(
        "--audience",
        metavar="N|ros2:/TOPIC",
        help="How many other people are present and watching (honne and tatemae: with the "
        "profile's expression on, an audience masks what is shown, never what is felt); "
        "or ros2:/TOPIC, a std_msgs/UInt8 count from a person tracker. The digit keys of "
        "the live view set it too.",
    ),
]


def note(line: str) -> None:
    """A line the user should know of, that is no error: on standard error."""
    print(f"avoidctl: note: {line}", file=sys.stderr)


def note_idle_audience(pipeline: "Pipeline", watched: bool) -> None:
    """Say it when an audience is given to a profile whose expression is off: it changes
    nothing then, which is easy to miss."""
    profile = pipeline.setup.loaded.profile
    if watched and not profile.expression.enabled:
        note(
            f"the audience changes nothing: profile {profile.name} has "
            "expression off (--set expression.enabled=true turns it on)"
        )


def split_audience(given: str | None) -> tuple[int, str | None]:
    """``run --audience``: (the count to start from, the ROS 2 topic to follow, if any)."""
    if given is None:
        return 0, None
    if given.startswith("ros2:"):
        return 0, given
    if not given.isdigit() or int(given) > MAX_AUDIENCE:
        raise usage_error(
            f"--audience {given!r}: expected how many people watch, 0-{MAX_AUDIENCE}, "
            "or ros2:/TOPIC"
        )
    return int(given), None


AudienceOpt = Annotated[
    int | None,
    typer.Option(
        "--audience",
        metavar="N",
        min=0,
        max=MAX_AUDIENCE,
        help="How many other people are present and watching (honne and tatemae: with the "
        "profile's expression on, an audience masks what is shown, never what is felt).",
    ),
]
SensorOpt = Annotated[
    str | None,
    typer.Option(
        "--sensor",
        metavar="PORT",
        help="Arduino port (device path or pyserial URL); default: found by USB.",
    ),
]
ArmPortOpt = Annotated[str, typer.Option("--arm", metavar="PORT", help="myCobot 280 port.")]
# The ports of a run, as `run` and `doctor` take them (doctor checks what run would use).
RunSensorOpt = Annotated[
    str | None,
    typer.Option(
        "--sensor",
        metavar="PORT",
        help="Arduino port (device path or pyserial URL), or ros2:/TOPIC for distances "
        "from a ROS 2 sensor_msgs/Range topic; default: the Arduino found by USB.",
    ),
]
SensorBaudOpt = Annotated[int, typer.Option(help="Sensor baud rate.")]
RunArmOpt = Annotated[
    str | None,
    typer.Option(
        help="myCobot 280 port, or 'none' to run without an arm; default /dev/ttyAMA0 "
        "(the myCobot 280 Pi's own)."
    ),
]
RunArmBaudOpt = Annotated[int, typer.Option(help="Arm baud rate (1000000 on the myCobot 280 Pi).")]
YesOpt = Annotated[
    bool, typer.Option("--yes", help="Do not ask before releasing the servos (scripts).")
]


def console(stderr: bool = False) -> Any:
    """Rich's console (on standard error when standard output carries data); off a
    terminal without COLUMNS, as wide as a table needs (rich's 80 columns cut headers:
    "acquaintan...", and folded paths in two)."""
    import os
    import sys

    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    wide = not stream.isatty() and not os.environ.get("COLUMNS")
    return Console(width=1000 if wide else None, stderr=stderr)


def output_option(out: Path | None) -> Path | None:
    """``--out -`` is standard output (/dev/stdout), as for most tools."""
    return Path("/dev/stdout") if out is not None and str(out) == "-" else out


def load_setup(profile: str, sets: list[str] | None) -> "Setup":
    from avoidctl.config.pipeline import load

    return load(profile, sets or [])


def build_pipeline(
    setup: "Setup",
    relationship: RelationshipName | RelationshipChoice | None,
    dominance: Dominance | None,
    calibration: tuple[float, float] = (1.0, 0.0),
) -> "Pipeline":
    from avoidctl.config.pipeline import Pipeline

    return Pipeline.build(setup, relationship, dominance, calibration)


def validate_each(files: list[Path], check: Callable[[Path], object]) -> None:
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


# Options whose value may be left out, and the value then (typer's parser has no optional
# values): ``--foxglove`` last or before another option is ``--foxglove=127.0.0.1:8765``.
OPTIONAL_VALUES = {"--foxglove": FOXGLOVE_ADDRESS}


def with_optional_values(argv: list[str]) -> list[str]:
    """The command line with each option of OPTIONAL_VALUES given its value where the
    user left it out."""
    given = []
    for i, arg in enumerate(argv):
        if arg in OPTIONAL_VALUES and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
            arg = f"{arg}={OPTIONAL_VALUES[arg]}"
        given.append(arg)
    return given


def usage_error(message: str) -> Exception:
    """A user's mistake, to raise: main() prints it and exits 2."""
    from avoidctl.errors import InputError

    return InputError(message)
