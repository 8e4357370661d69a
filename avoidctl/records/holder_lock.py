"""A lock held for as long as a command works on something that must have one worker at a
time (a study's participant, a person's strain). It is the kernel's (``flock``) on a
file, so a holder that dies for any reason, SIGKILL and power cuts included, holds it no
longer; the file keeps the holder's PID and start time, for the message to a second
comer and to say that a dead holder's lock was taken over. Nothing waits: a lock another
holds is the caller's error, at once.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from avoidctl.errors import InputError, Problem


@dataclass(frozen=True, slots=True)
class Holder:
    """The process a lock file names."""

    pid: int
    started_at: str

    def line(self) -> str:
        return f"{self.pid} {self.started_at}\n"

    def described(self) -> str:
        return f"PID {self.pid}, started {self.started_at}"

    @classmethod
    def parse(cls, text: str) -> Holder | None:
        pid, _, started_at = text.strip().partition(" ")
        return cls(int(pid), started_at) if pid.isdigit() else None


@contextlib.contextmanager
def holder_lock(path: Path, busy: Callable[[Holder | None], Problem]) -> Iterator[Holder | None]:
    """Hold the lock at ``path`` for the ``with`` block; it yields the holder whose lock
    was taken over (it died without releasing it), else None. Held by another:
    InputError of ``busy(that holder)``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(busy(Holder.parse(_text(fd)))) from None
        before = Holder.parse(_text(fd))  # a holder that ended without clearing it
        now = Holder(os.getpid(), datetime.now(UTC).isoformat(timespec="seconds"))
        _write(fd, now.line())
        try:
            yield before
        finally:
            # a child forked meanwhile (a helper) shares the lock and ends too: only its
            # holder clears the file, which stays (unlinking it would let two holders
            # lock two files)
            if os.getpid() == now.pid:
                _write(fd, "")
    finally:
        os.close(fd)  # and with it the lock, once no forked child holds it either


def _text(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    return os.read(fd, 200).decode("utf-8", "replace")


def _write(fd: int, text: str) -> None:
    os.ftruncate(fd, 0)
    os.pwrite(fd, text.encode(), 0)
