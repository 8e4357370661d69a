"""CSV files in, as spreadsheets write them: a UTF-8 byte order mark (Excel's "CSV UTF-8")
is no part of the first column's name, and a row with more fields than the header, or too
few to hold a column that is read (a torn last line), is an error naming its line."""

from __future__ import annotations

import contextlib
import csv
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TextIO

from avoidctl.errors import InputError, Problem


@contextlib.contextmanager
def opened(path: Path) -> Iterator[TextIO]:
    """The file as text without its BOM; a file that cannot be read or decoded, or that
    the csv module cannot parse, is the user's input to fix."""
    source = str(path)
    try:
        handle = path.open(newline="", encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(Problem("file not found", source=source)) from None
    except OSError as exc:
        raise InputError(Problem(f"cannot read: {exc.strerror}", source=source)) from None
    with handle:
        try:
            yield handle
        except UnicodeDecodeError:
            raise InputError(
                Problem("not a text CSV file (undecodable bytes)", source=source)
            ) from None
        except csv.Error as exc:
            raise InputError(Problem(f"broken CSV: {exc}", source=source)) from None


def check_width(
    row: Sequence[str],
    width: int,
    columns: Sequence[tuple[str, int]],
    source: str,
    line: int,
    *,
    whole: bool = False,
) -> None:
    """``row`` has no more fields than the header's ``width`` and holds every column read
    (name, index); with ``whole`` (a file avoidctl wrote), exactly ``width``."""
    if whole and len(row) < width:
        raise InputError(
            Problem(
                f"the row has {len(row)} of the header's {width} fields: avoidctl writes "
                "whole rows, so this one was torn or cut",
                source=source,
                line=line,
            )
        )
    if len(row) > width:
        raise InputError(
            Problem(
                f"{len(row)} fields, but the header names {width}: a comma too many, or a "
                "cell holding a comma without quotes?",
                source=source,
                line=line,
            )
        )
    for name, index in columns:
        if index >= len(row):
            raise InputError(
                Problem(
                    f"the row ends after {len(row)} of the header's {width} fields, before "
                    "this column (a torn or cut line?)",
                    source=source,
                    line=line,
                    field=name,
                )
            )
