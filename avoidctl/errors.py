"""The one exception for "the user's input is wrong".

Every loader raises it with where the problem is (file, line, field) and what was
expected, so the CLI can print one clear line per problem and exit 2 instead of a
traceback.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing wrong in one place of a user's input."""

    message: str
    source: str | None = None
    line: int | None = None
    field: str | None = None

    def __str__(self) -> str:
        where = self.source or ""
        if self.line is not None:
            where = f"{where}:{self.line}"
        parts = [p for p in (where, self.field) if p]
        return ": ".join([*parts, self.message])


def check_output_path(path: Path, option: str, *, inputs: Mapping[Path, str] | None = None) -> None:
    """A file the user asked us to write: not a folder, in a folder that exists, and none
    of the command's ``inputs`` (each with what it is, for the message: a log, its
    sidecar, a profile), which writing it would destroy."""
    if path.is_dir():
        raise InputError(Problem("is a folder; give a file name", source=str(path), field=option))
    if not path.parent.is_dir():
        raise InputError(
            Problem(f"the folder {path.parent} does not exist", source=str(path), field=option)
        )
    target = path.resolve()
    for given, what in (inputs or {}).items():
        if target == given.resolve():
            raise InputError(
                Problem(
                    f"is {what}: writing it would destroy it; choose another name",
                    source=str(path),
                    field=option,
                )
            )


class InputError(Exception):
    """The user's input (a file, an option, a value) is wrong; exit status 2."""

    def __init__(self, problems: list[Problem] | Problem | str) -> None:
        if isinstance(problems, str):
            problems = Problem(problems)
        self.problems = [problems] if isinstance(problems, Problem) else list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


# The optional extras: the modules each installs and what needs them (require_extra's
# refusal and avoidctl doctor's list both read it).
EXTRAS: dict[str, tuple[tuple[str, ...], str]] = {
    "ros2": (("cyclonedds",), "run --sensor ros2:/TOPIC, --ros2"),
    "fit": (("scipy",), "avoidctl fit"),
    "plot": (("matplotlib",), "--plot"),
    "study": (("pyarrow",), "study export --frames"),
    "mcap": (("mcap", "mcap_ros2"), "export --format mcap"),
    "foxglove": (("foxglove",), "run --foxglove, export --schemas foxglove"),
    "cluster": (("distributed",), "sweep and fit --scheduler"),
}


def require_extra(extra: str, needed_for: str) -> None:
    """The user's error, in one line naming the extra to install, when a package of an
    optional extra a command needs is not there (exit 2, never a ModuleNotFoundError)."""
    import importlib

    for module in EXTRAS[extra][0]:
        try:
            importlib.import_module(module)
        except ImportError:
            raise InputError(
                f"{needed_for} needs the {module} package: pip install 'avoidctl[{extra}]'"
            ) from None


def drop_stdout() -> None:
    """Point standard output at /dev/null once it cannot be written (full, or its reader
    gone): what is still buffered, and anything printed later, then goes nowhere instead
    of failing again at exit."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
