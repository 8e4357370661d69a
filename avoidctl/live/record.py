"""The record of a run: its frame log and the JSON sidecar beside it, which says how the
run was set up and how it ended, so that the log replays as it ran.

A study keeps these as evidence, so a run's log is created exclusively before anything
else happens (two runs can never write one file, nor an earlier log be overwritten),
every frame is on disk once written, and a write that fails (a full disk, a removed
drive) leaves whole rows only.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
from collections.abc import Callable
from datetime import datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from avoidctl.errors import InputError, Problem
from avoidctl.records.frame_log import FRAME_COLUMNS, frame_lines
from avoidctl.records.run_files import sidecar_for
from avoidctl.step.envelope import Commands
from avoidctl.step.model import Frames

DEFAULT_FOLDER = Path("runs")
RESERVE_BYTES = 16 * 1024  # room in the sidecar for how the run ended, even on a full disk


class LogFailed(Exception):
    """Writing the run log or its sidecar failed mid-run: the machine's fault, not the
    user's input; ``why``: the system's words (No space left on device)."""

    def __init__(self, message: str, why: str) -> None:
        super().__init__(message)
        self.why = why


def default_stem(relationship: str | float, dominance: str) -> str:
    """``runs/``'s name for a run started now; a second run in the same second gets -2."""
    return f"{datetime.now().strftime('%Y%m%d-%H%M%S')}-{relationship}-{dominance}"


def _create(path: Path) -> int:
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)


class RunRecord:
    """The run's log and sidecar, both created exclusively (O_EXCL) at once."""

    def __init__(self, log: Path, log_fd: int, columns: tuple[str, ...] = FRAME_COLUMNS) -> None:
        self.log = log
        self.sidecar = sidecar_for(log)
        self.data: dict[str, Any] = {}
        self._unrecorded: dict[str, str] = {}  # fields whose write failed: why
        self.rows = 0
        self._fd: int | None = log_fd
        self._size = 0
        self._append(",".join(columns).encode() + b"\n")

    @classmethod
    def create(
        cls, given: Path | None, stem: Callable[[], str], columns: tuple[str, ...] = FRAME_COLUMNS
    ) -> RunRecord:
        """The log at ``given`` (an error, exit 2, if it or its sidecar exists), or a new
        name in ``runs/`` that no other run has taken; ``columns``: its header."""
        if given is not None:
            return cls._at(given, columns, taken_is_error=True)
        base = stem()
        for attempt in range(1, 1000):
            path = DEFAULT_FOLDER / (base + ("" if attempt == 1 else f"-{attempt}") + ".csv")
            with contextlib.suppress(FileExistsError):
                return cls._at(path, columns, taken_is_error=False)
        raise InputError(Problem("no free run log name", source=str(DEFAULT_FOLDER)))

    @classmethod
    def _at(cls, path: Path, columns: tuple[str, ...], *, taken_is_error: bool) -> RunRecord:
        def refused(why: str) -> InputError:
            return InputError(Problem(why, source=str(path), field="--log"))

        if not taken_is_error:
            path.parent.mkdir(parents=True, exist_ok=True)  # runs/, made on first use
        elif not path.parent.is_dir():  # as --out: a typo in a study's folder is no folder
            what = "is a file" if path.parent.exists() else "does not exist"
            raise refused(f"cannot write the run log: the folder {path.parent} {what}")
        try:
            log_fd = _create(path)
        except FileExistsError:
            if not taken_is_error:
                raise
            raise refused(
                "already exists; choose another --log (a run log is never overwritten)"
            ) from None
        except OSError as exc:
            raise refused(f"cannot write the run log: {exc.strerror}") from None
        sidecar = sidecar_for(path)
        try:
            os.close(_create(sidecar))
        except OSError as exc:
            os.close(log_fd)
            path.unlink()
            if isinstance(exc, FileExistsError) and not taken_is_error:
                raise
            why = "already exists" if isinstance(exc, FileExistsError) else exc.strerror
            raise refused(f"the sidecar {sidecar.name} {why}; choose another --log") from None
        return cls(path, log_fd, columns)

    def _append(self, data: bytes) -> None:
        """All of ``data`` or, when the write fails, none of it: the file is cut back to
        the last whole row."""
        assert self._fd is not None
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._fd, view) :]
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            why = exc.strerror or str(exc)
            raise LogFailed(f"cannot write the run log {self.log}: {why}", why) from None
        self._size += len(data)

    def write_frames(
        self,
        times_s: np.ndarray,
        frames: Frames,
        commands: Commands,
        each: np.ndarray | None = None,
    ) -> None:
        self._append(frame_lines(times_s, frames, commands, each))
        self.rows += len(frames)

    def write_sidecar(self, **fields: Any) -> None:
        """Set fields of the sidecar and replace it whole (never half written).

        It is padded with ``RESERVE_BYTES`` of spaces (JSON allows them) so that, when the
        disk is full, the record of how the run ended can still be written over the space
        the file already holds. A write that fails leaves the record as it was, here as
        on disk, and its fields are named in the end's ``not_recorded``: a reload's ~20 KB
        kept in the record on a nearly full disk left no room for the end."""
        data = {**self.data, **fields}
        try:
            self._replace(data, RESERVE_BYTES)
        except LogFailed as exc:
            self._unrecorded |= {k: exc.why for k, v in fields.items() if self.data.get(k) != v}
            raise
        self.data = data

    def write_end(self, end: dict[str, Any], **kept: Any) -> None:
        """How the run ended (``end``), with what the run kept as it went (``kept``, such as
        every reload), as the sidecar's last write. The end is always written: when the
        disk has no room for ``kept``, the end goes over the reserve beside the record as
        last written, and ``not_recorded`` names what is not in it and why."""
        unrecorded = {k: why for k, why in self._unrecorded.items() if k not in kept}
        data = {**self.data, **kept, **end}
        try:
            self._replace(_noted(data, unrecorded), 0)
        except LogFailed as exc:
            left = unrecorded | {k: exc.why for k, v in kept.items() if self.data.get(k) != v}
            data = {**self.data, **end}
            self._replace(_noted(data, left), 0)
        self.data = data

    def _replace(self, data: dict[str, Any], reserve: int) -> None:
        """The sidecar replaced by ``data`` and ``reserve`` bytes of spaces, through a new
        file; on a full disk, over the file's own space if ``data`` and the reserve fit."""
        text = json.dumps(data, indent=2, default=str).encode() + b"\n"
        tmp = self.sidecar.with_name(self.sidecar.name + ".tmp")
        try:
            tmp.write_bytes(text + b" " * reserve)
            os.replace(tmp, self.sidecar)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            if not self._write_in_place(text, reserve):
                why = exc.strerror or str(exc)
                raise LogFailed(f"cannot write the sidecar {self.sidecar}: {why}", why) from None

    def _write_in_place(self, text: bytes, reserve: int) -> bool:
        """Write ``text`` over the sidecar's own space (no new blocks needed), padded to
        the size it had; False if it does not fit with ``reserve`` left over, or cannot
        be written."""
        try:
            with self.sidecar.open("r+b") as handle:
                size = handle.seek(0, os.SEEK_END)
                if len(text) + reserve > size:
                    return False
                handle.seek(0)
                handle.write(text.ljust(size))
        except OSError:
            return False
        return True

    def close(self) -> None:
        """Close the log; a run that wrote no frame (it failed, or its output closed, before
        the first) leaves neither log nor sidecar to block the name."""
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
        if self.rows == 0:
            self.log.unlink(missing_ok=True)
            self.sidecar.unlink(missing_ok=True)


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("avoidctl", "pymycobot", "pyserial", "pydantic"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[name] = metadata.version(name)
    return out


def _noted(data: dict[str, Any], unrecorded: dict[str, str]) -> dict[str, Any]:
    """``data`` with ``not_recorded`` (each field left out, and why) when any was."""
    return {**data, "not_recorded": unrecorded} if unrecorded else data
