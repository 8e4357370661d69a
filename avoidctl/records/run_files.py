"""The files of one run: its log and, beside it, its sidecar ``RUN.run.json`` (the settings
it ran with, its reloads, marks and end). The sidecar's name is not the one a user reaches
for when saving what a command prints (``replay RUN.csv --json > RUN.json`` or ``--out
RUN.json``), so that such an output can never stand for, or replace, a run's settings.
Runs recorded before this name was taken have their sidecar at ``RUN.json``; it is read
when no ``RUN.run.json`` is there and it begins as every sidecar does, with the log's
name (``{"log": ...``): an empty file (what a shell's ``> RUN.json`` leaves before the
command writes) or a command's output saved there is not taken for one."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path

SIDECAR_SUFFIX = ".run.json"
SIDECAR_START = re.compile(rb'\s*\{\s*"log"\s*:')


def sidecar_for(log: Path) -> Path:
    """Where a run that writes ``log`` puts its sidecar."""
    return log.with_suffix(SIDECAR_SUFFIX)


def legacy_sidecar(log: Path) -> Path:
    """Where a run of an earlier avoidctl put its sidecar."""
    return log.with_suffix(".json")


def existing_sidecar(log: Path) -> Path | None:
    """The sidecar ``log`` was recorded with, or None when it has none."""
    current = sidecar_for(log)
    if current.exists():
        return current
    legacy = legacy_sidecar(log)
    if not legacy.is_file():
        return legacy if legacy.exists() else None  # a FIFO or device: refused when read
    try:
        with legacy.open("rb") as handle:
            start = handle.read(256)
    except OSError:
        return legacy  # unreadable: said when it is read
    return legacy if SIDECAR_START.match(start) else None


def read_files(logs: Iterable[Path], others: Mapping[str, str | Path | None]) -> dict[Path, str]:
    """The files a command reading ``logs`` (and ``others``: what each is, and a path or
    name given for it) reads or would read, each with what it is: what its output may
    never be written over (``check_output_path``). A name that is no file (a profile's
    name) is none of them."""
    names: dict[Path, str] = {}
    for log in logs:
        names[log] = f"the input log {log.name}"
        names[sidecar_for(log)] = f"the name of {log.name}'s sidecar (the run's settings)"
        legacy = existing_sidecar(log)
        if legacy is not None:
            names[legacy] = f"{log.name}'s sidecar (the run's settings)"
    for what, given in others.items():
        if given is not None and Path(given).is_file():
            names[Path(given)] = what
    return names
