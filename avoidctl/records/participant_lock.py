"""One runner per participant. Two ``study run`` of one participant at once would both run
its next trial (two complete attempts, overlapping in time, for one position of the
plan), so a run holds an exclusive lock on the participant for as long as it runs, taken
before the first prompt. The lock is the kernel's (``flock``) on a file in the study's
data folder, so a runner that dies for any reason, SIGKILL and power cuts included,
holds it no longer; the file keeps the holder's PID and start time, for the message to a
second runner and to say that a dead runner's lock was taken over.

IDs that differ only in case or in the leading zeros of a number (``P01``, ``p01``,
``P1``) are one participant: they share one lock, and a run under another spelling of a
participant already in the data is refused, naming it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from avoidctl.errors import InputError, Problem


def identity(participant: str) -> str:
    """What makes two IDs one participant: their letters in any case, their numbers'
    values (``P01`` and ``p1`` are ``p1``)."""
    return re.sub(r"\d+", lambda number: str(int(number.group())), participant).casefold()


@dataclass(frozen=True, slots=True)
class Holder:
    """The runner a lock file names."""

    pid: int
    started_at: str

    def line(self) -> str:
        return f"{self.pid} {self.started_at}\n"

    @classmethod
    def parse(cls, text: str) -> Holder | None:
        pid, _, started_at = text.strip().partition(" ")
        return cls(int(pid), started_at) if pid.isdigit() else None


def lock_path(data_dir: Path, participant: str) -> Path:
    return data_dir / f".{identity(participant)}.lock"


@contextlib.contextmanager
def participant_lock(data_dir: Path, participant: str) -> Iterator[Holder | None]:
    """Hold the participant's lock for the ``with`` block; it yields the runner whose lock
    was taken over (it died without releasing it), else None. Another runner holding it
    is the user's error, naming it, at once: nothing waits."""
    data_dir.mkdir(parents=True, exist_ok=True)
    path = lock_path(data_dir, participant)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = Holder.parse(_text(fd))
            by = "" if holder is None else f" (PID {holder.pid}, started {holder.started_at})"
            raise InputError(
                Problem(
                    f"{participant} is being run by another `avoidctl study run`{by}: one "
                    "runner per participant; wait for it to end, or stop it",
                    source=str(data_dir.parent),
                    field="--participant",
                )
            ) from None
        before = Holder.parse(_text(fd))  # a runner that ended without clearing it
        now = Holder(os.getpid(), datetime.now(UTC).isoformat(timespec="seconds"))
        _write(fd, now.line())
        try:
            yield before
        finally:
            _write(fd, "")  # the file stays (unlinking it would let two runners lock two files)
    finally:
        os.close(fd)  # and with it the lock


def spelled_otherwise(data_dir: Path, participant: str) -> str | None:
    """A participant in the data who is ``participant`` under another spelling."""
    if not data_dir.is_dir():
        return None
    key = identity(participant)
    return next(
        (
            folder.name
            for folder in sorted(data_dir.iterdir())
            if folder.is_dir() and folder.name != participant and identity(folder.name) == key
        ),
        None,
    )


def _text(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    return os.read(fd, 200).decode("utf-8", "replace")


def _write(fd: int, text: str) -> None:
    os.ftruncate(fd, 0)
    os.pwrite(fd, text.encode(), 0)
