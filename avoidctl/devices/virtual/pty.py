"""A raw pseudo-terminal pair, optionally reachable through a stable symlink.

The emulator serves the master side; a client opens the slave's path like a serial
device. The emulator keeps the slave open too, so a client closing and reopening the
port does not end the pty. A symlink (``link``) lets a device be unplugged and plugged
back at the same path, as a USB device comes back at the same /dev name.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty
from pathlib import Path
from typing import Self

from avoidctl.errors import InputError, Problem


class Pty:
    def __init__(self, link: Path | None = None) -> None:
        if link is not None and (link.exists() or link.is_symlink()):
            raise InputError(
                Problem("already exists; choose a free path for --link", source=str(link))
            )
        if link is not None and not link.parent.is_dir():
            raise InputError(Problem(f"the folder {link.parent} does not exist", source=str(link)))
        self.link = link
        self.master = -1
        self.slave = -1
        self.open()

    def open(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self.slave)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(os.ttyname(self.slave))
            tmp.replace(self.link)

    @property
    def path(self) -> str:
        return str(self.link) if self.link is not None else self.device

    @property
    def is_open(self) -> bool:
        return self.master >= 0

    def read(self, timeout_s: float) -> bytes:
        """Bytes the client wrote, waiting at most ``timeout_s``; b'' if none."""
        if self.master < 0:
            return b""
        ready, _, _ = select.select([self.master], [], [], timeout_s)
        if not ready:
            return b""
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def write(self, data: bytes) -> None:
        if self.master < 0:
            return
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self.master, data)

    def unplug(self) -> None:
        """Close both sides: the client's next read or write fails, as on a pulled cable."""
        for fd in (self.master, self.slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master = self.slave = -1
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()

    def close(self) -> None:
        self.unplug()


class PtyDevice:
    """A virtual device: a pty and a thread serving it, started and stopped together."""

    name = "virtual-device"

    def __init__(self, link: Path | None = None) -> None:
        self.pty = Pty(link)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=self.name, daemon=True)

    @property
    def path(self) -> str:
        return self.pty.path

    def start(self) -> Self:
        self.rewind()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.pty.close()

    def rewind(self) -> None:
        """Start the device's script again (when a run's loop starts); none by default."""

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _serve(self) -> None:
        raise NotImplementedError
