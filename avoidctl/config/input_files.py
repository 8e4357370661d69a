"""Every file avoidctl reads is checked here first: a regular file, of at most the size a
file of its kind can be. ``/dev/zero`` given as a log never ends and a FIFO never opens
until someone writes to it, so anything that is not a regular file (a device, a FIFO, a
socket, a folder, or a symlink to one) is refused by name before it is opened, and so is
a file far larger than any of its kind (a run log of a month is some 250 MB). In a CSV
(a log, a table) no line may pass MAX_LINE bytes: the readers hold a line whole, and a
50 MB line of commas took 900 MB as its 50M cells. A file that is missing is left to the
reader, which says so in its own words.
"""

from __future__ import annotations

import functools
import stat
from pathlib import Path
from typing import Literal

from avoidctl.errors import InputError, Problem

Kind = Literal["log", "table", "sidecar", "record", "yaml"]

_MIB = 1 << 20
LIMITS: dict[Kind, int] = {
    "log": 8 << 30,  # a distance or frame log: 8 GiB, some 100M frames
    "table": 256 * _MIB,  # a trials table, a calibration's measurements
    "sidecar": 64 * _MIB,  # a run's settings, its files, its reloads and marks
    "record": _MIB,  # a saved calibration, a person's strain
    "yaml": _MIB,  # a profile is ~7 KB, a motion ~2 KB
}
MAX_LINE = _MIB  # a row of a CSV: thousands of columns of long cells
_CSV_KINDS: tuple[Kind, ...] = ("log", "table")
_NAMES: dict[Kind, str] = {
    "log": "log",
    "table": "table",
    "sidecar": "sidecar",
    "record": "record",
    "yaml": "YAML file",
}
_WHAT = {
    stat.S_IFDIR: "a folder",
    stat.S_IFCHR: "a device",
    stat.S_IFBLK: "a device",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFSOCK: "a socket",
}


def check_input(path: Path, kind: Kind) -> None:
    """``path`` may be read as a file of ``kind``: the user's error naming it if it is not
    a regular file or is larger than LIMITS[kind]; nothing is said of a missing one."""
    try:
        info = path.stat()  # follows a symlink to what it names
    except FileNotFoundError:
        return
    except OSError as exc:
        raise InputError(Problem(f"cannot read: {exc.strerror}", source=str(path))) from None
    if not stat.S_ISREG(info.st_mode):
        what = _WHAT.get(stat.S_IFMT(info.st_mode), "not a file")
        raise InputError(
            Problem(f"is {what}, not a regular file: avoidctl reads files only", str(path))
        )
    if info.st_size > LIMITS[kind]:
        raise _too_large(path, info.st_size, kind)
    if kind in _CSV_KINDS and info.st_size > MAX_LINE:
        _check_lines(path, (info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns))


@functools.lru_cache(maxsize=64)
def _check_lines(path: Path, version: tuple[int, int, int, int]) -> None:
    """No line of the file passes MAX_LINE bytes, found at memchr speed: it is read in
    blocks of half that, so a line inside one block is short enough, and only the line
    running on from one block into the next (``run``: its bytes so far) is measured.
    Once per ``version`` of the file (device, inode, size, modification time): a reader
    opens a log more than once (its header, its blocks, a problem's line), and an 8 GiB
    log was scanned each time; a file found wrong raises again, as nothing is kept."""
    run = 0
    offset = 0  # the block's place in the file
    with path.open("rb") as handle:
        while block := handle.read(MAX_LINE // 2):
            first = block.find(b"\n")
            run += len(block) if first == -1 else first
            if run > MAX_LINE:
                handle.seek(0)
                start = offset + (len(block) if first == -1 else first) - run
                raise InputError(
                    Problem(
                        f"the line is over {MAX_LINE:,} bytes: not a CSV avoidctl reads "
                        "(a row of a log or table is some tens of bytes)",
                        source=str(path),
                        line=handle.read(start).count(b"\n") + 1,
                    )
                )
            if first != -1:
                run = len(block) - block.rfind(b"\n") - 1
            offset += len(block)


def read_input(path: Path, kind: Kind) -> str:
    """The text of a file of ``kind``, checked first (a missing or undecodable one raises
    as reading it does: FileNotFoundError, UnicodeDecodeError)."""
    check_input(path, kind)
    with path.open("rb") as handle:
        raw = handle.read(LIMITS[kind] + 1)  # it may have grown since it was checked
    if len(raw) > LIMITS[kind]:
        raise _too_large(path, len(raw), kind)
    return raw.decode("utf-8")


def _too_large(path: Path, size: int, kind: Kind) -> InputError:
    limit = LIMITS[kind]
    return InputError(
        Problem(
            f"is {size:,} bytes; a {_NAMES[kind]} here is at most {limit:,} ({limit / _MIB:g} MiB)",
            source=str(path),
        )
    )
