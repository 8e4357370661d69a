"""A serial port held by one program at a time, and who holds it when it is taken.

Two programs writing to one arm would each send it their own moves. So the port is
opened once more and locked (an advisory ``flock``, as pyserial's ``exclusive=True``
takes it) for as long as it is used: a second avoidctl on the same port finds the lock
taken and stops before it writes anything. A program that opens the port without a lock
(a pymycobot script, a serial console's getty, minicom) is found among the open files
of /proc. Either way the user is told which process it is, by PID and command line.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from avoidctl.errors import InputError, Problem

PROC = Path("/proc")


def lock_port(port: str, option: str) -> int:
    """A descriptor of ``port`` holding its lock, for the caller to close when done; the
    port in use by another process is the user's input to fix (exit 2). Where there is no
    /proc (not Linux), the lock alone is taken."""
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise _in_use(port, option, _lock_holder(port)) from None
    holders = _holders(port)
    if holders:
        os.close(fd)
        raise _in_use(port, option, holders[0])
    return fd


def _in_use(port: str, option: str, pid: int | None) -> InputError:
    who = "another process" if pid is None else f"PID {pid} ({_command(pid)})"
    return InputError(
        Problem(
            f"the port is in use by {who}; stop it, or give another port with {option}",
            source=port,
            field=option,
        )
    )


def _command(pid: int) -> str:
    try:
        words = (PROC / str(pid) / "cmdline").read_bytes().split(b"\0")
    except OSError:
        return "its command is not readable"
    return " ".join(w.decode(errors="replace") for w in words if w) or "no command line"


def _lock_holder(port: str) -> int | None:
    """The process whose flock on ``port`` is listed in /proc/locks (major:minor of the
    file system in hex, and the inode)."""
    st = os.stat(port)
    inode = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    with contextlib.suppress(OSError):
        for line in (PROC / "locks").read_text().splitlines():
            fields = line.split()
            if len(fields) > 5 and fields[1] == "FLOCK" and fields[5] == inode:
                return int(fields[4])
    return None


def _holders(port: str) -> list[int]:
    """Other processes with ``port`` open, leaving out this one and, for a pseudo-terminal,
    the process serving it (it holds the master side and keeps the port open too)."""
    device = os.path.realpath(port)
    index = device.removeprefix("/dev/pts/") if device.startswith("/dev/pts/") else None
    found = []
    for entry in _processes():
        links = _open_files(entry)
        if device in links.values() and not (index and _serves_pty(entry, links, index)):
            found.append(int(entry.name))
    return found


def _processes() -> list[Path]:
    try:
        mine = str(os.getpid())
        return [p for p in PROC.iterdir() if p.name.isdigit() and p.name != mine]
    except OSError:
        return []


def _open_files(process: Path) -> dict[str, str]:
    """The process's descriptors and what each is open on; none where it may not be read."""
    out = {}
    with contextlib.suppress(OSError):
        for fd in (process / "fd").iterdir():
            with contextlib.suppress(OSError):
                out[fd.name] = os.readlink(fd)
    return out


def _serves_pty(process: Path, links: dict[str, str], index: str) -> bool:
    """The process holds the master side of pty ``index`` (fdinfo's tty-index, Linux 4.16
    on); without tty-index, any master side counts."""
    for fd, target in links.items():
        if target not in ("/dev/ptmx", "/dev/pts/ptmx"):
            continue
        try:
            info = (process / "fdinfo" / fd).read_text()
        except OSError:
            continue
        tty = next((ln.split()[1] for ln in info.splitlines() if ln.startswith("tty-index")), None)
        if tty is None or tty == index:
            return True
    return False
