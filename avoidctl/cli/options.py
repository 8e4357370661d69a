"""What more than one command shares: the option types (one flag, one help text, everywhere)
and the small helpers that load a profile, build the pipeline and report a user's mistake."""

import difflib
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from avoidctl.step.names import Dominance, RelationshipName

if TYPE_CHECKING:
    from avoidctl.config.pipeline import Pipeline, Setup

E = TypeVar("E", bound=StrEnum)


def choice_option(kind: type[E], *names: str, help: str) -> Any:
    """An option taking one of ``kind``'s values, in any case (`Friend`, `HIGH`), shown as
    ``a|b|c``; a text that is none of them is named with the closest value."""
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

    return typer.Option(*names, parser=parse, metavar="|".join(values), help=help)


ProfileOpt = Annotated[
    str,
    typer.Option(
        "--profile",
        "-p",
        help=(
            "Profile name (looked up in ./personalities, the config dir, then the shipped "
            "ones) or a YAML path."
        ),
    ),
]
RelOpt = Annotated[
    RelationshipName | None,
    choice_option(
        RelationshipName,
        "--relationship",
        "-r",
        help="Who approaches; default: the profile's own `relationship`.",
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
SensorOpt = Annotated[
    str | None,
    typer.Option(
        "--sensor", help="Arduino port (device path or pyserial URL); default: found by USB."
    ),
]
ArmPortOpt = Annotated[str, typer.Option("--arm", help="myCobot 280 port.")]
YesOpt = Annotated[
    bool, typer.Option("--yes", help="Do not ask before releasing the servos (scripts).")
]


def console() -> Any:
    from rich.console import Console

    return Console()


def load_setup(profile: str, sets: list[str] | None) -> "Setup":
    from avoidctl.config.pipeline import load

    return load(profile, sets or [])


def build_pipeline(
    setup: "Setup",
    relationship: RelationshipName | None,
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


def usage_error(message: str) -> Exception:
    """A user's mistake, to raise: main() prints it and exits 2."""
    from avoidctl.errors import InputError

    return InputError(message)
