"""CSV files in, as spreadsheets write them: a UTF-8 byte order mark (Excel's "CSV UTF-8")
is no part of the first column's name, and a row with more fields than the header, or too
few to hold a column that is read (a torn last line), is an error naming its line."""

from __future__ import annotations

import contextlib
import csv
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TextIO

from avoidctl.config.input_files import Kind, check_input
from avoidctl.errors import InputError, Problem

MAX_HEADER_CHARS = 1 << 16  # a header line: a few hundred columns of long names
MAX_COLUMNS = 4096


@contextlib.contextmanager
def opened(path: Path, kind: Kind = "table") -> Iterator[TextIO]:
    """The file as text without its BOM; a file that is not a regular one of its kind's
    size (``check_input``), cannot be read or decoded, or that the csv module cannot
    parse, is the user's input to fix."""
    source = str(path)
    check_input(path, kind)
    try:
        handle = path.open(newline="", encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(Problem("file not found", source=source)) from None
    except OSError as exc:
        raise InputError(Problem(f"cannot read: {exc.strerror}", source=source)) from None
    with handle:
        try:
            _check_header(handle, source)
            yield handle
        except UnicodeDecodeError:
            raise InputError(
                Problem("not a text CSV file (undecodable bytes)", source=source)
            ) from None
        except csv.Error as exc:
            raise InputError(Problem(f"broken CSV: {exc}", source=source)) from None


def _check_header(handle: TextIO, source: str) -> None:
    """A header line of at most MAX_HEADER_CHARS and MAX_COLUMNS names, read before the
    csv module holds it whole (a 40 MB header of 20M columns took 1.6 GB); the handle is
    back at the start after."""
    first = handle.readline(MAX_HEADER_CHARS + 1)
    handle.seek(0)
    if len(first) > MAX_HEADER_CHARS and not first.endswith("\n"):
        raise InputError(
            Problem(
                f"the header line is over {MAX_HEADER_CHARS:,} characters: not a CSV "
                "avoidctl reads",
                source=source,
                line=1,
            )
        )
    if first.count(",") >= MAX_COLUMNS:
        raise InputError(
            Problem(
                f"the header names {first.count(',') + 1:,} columns; at most {MAX_COLUMNS:,}",
                source=source,
                line=1,
            )
        )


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


def named_cells(path: Path, columns: Sequence[str]) -> Iterator[tuple[int, list[str]]]:
    """(line, the cells of ``columns``, stripped) of each non-empty row of a CSV whose
    header names them (in any case, in any order, among others): a header without them, or
    a row that does not hold them (``check_width``), is an error naming the file and line."""
    source = str(path)
    with opened(path) as handle:
        rows = csv.reader(handle)
        names = [n.strip().lower() for n in next(rows, [])]
        if not all(name in names for name in columns):
            raise InputError(
                Problem(f"expected the columns {' and '.join(columns)}", source=source, line=1)
            )
        read = [(name, names.index(name)) for name in columns]
        for row in rows:
            if not row:
                continue
            check_width(row, len(names), read, source, rows.line_num)
            yield rows.line_num, [row[i].strip() for _, i in read]
