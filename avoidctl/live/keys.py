"""The experimenter's keys during a run, read without ever making the loop wait.

On a terminal the loop reads whatever keys were pressed since the frame before: space
marks the moment, ``n`` starts a typed note (Enter keeps it, Esc drops it), a digit sets
the audience (how many people watch), ``e`` asks the trial to end (a study's trial ends
on it; a plain run ignores it). The terminal is put in cbreak mode (keys arrive one by
one, unechoed; Ctrl-C still interrupts) only while the loop runs, and restored however
it ends. When standard input is not a terminal, or the run is a background job (which
the terminal would stop for touching it), nothing is read: a run under a script or a
test is not changed by this.
"""

from __future__ import annotations

import contextlib
import os
import select
import sys
from typing import IO, Any, Protocol

MARK_KEY = " "
NOTE_KEY = "n"
END_KEY = "e"
ENTER = ("\n", "\r")
ESCAPE = "\x1b"
BACKSPACE = ("\x7f", "\b")
HELP = "keys: space = mark, n = note, 0-9 = audience, e = end (a study's trial)"


class Messages(Protocol):
    def message(self, text: str) -> None: ...


class KeyReader:
    """The keys pressed so far, from a terminal in cbreak mode; none from anything else."""

    def __init__(self, stream: IO[Any] | None = None) -> None:
        self._stream = stream if stream is not None else sys.stdin
        self._fd: int | None = None
        self._saved: list[Any] | None = None

    def open(self) -> bool:
        """Take the terminal, if there is one in the foreground; whether keys will be read."""
        import termios
        import tty

        try:
            fd = self._stream.fileno()
            if not os.isatty(fd) or os.tcgetpgrp(fd) != os.getpgrp():
                return False
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd, termios.TCSANOW)
        except (OSError, ValueError, termios.error):
            return False
        self._fd = fd
        return True

    def read(self) -> str:
        """Every key pressed since the last read, at once; "" when there is none."""
        if self._fd is None:
            return ""
        got = b""
        with contextlib.suppress(OSError):
            while select.select([self._fd], [], [], 0)[0]:
                chunk = os.read(self._fd, 1024)
                if not chunk:  # the terminal is gone
                    break
                got += chunk
        return got.decode("utf-8", errors="ignore")

    def close(self) -> None:
        """The terminal as it was (nothing to do if it was never taken, or is gone)."""
        import termios

        if self._fd is not None and self._saved is not None:
            with contextlib.suppress(OSError, termios.error):
                termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
        self._fd = None


class Keys:
    """What the experimenter's keys did in this run: the marks, notes and audience changes
    (each with its frame and time, for the sidecar), the audience now, and whether the end
    key was pressed."""

    def __init__(self, audience: int = 0, reader: KeyReader | None = None) -> None:
        self.reader = reader if reader is not None else KeyReader()
        self.audience = audience
        self.marks: list[dict[str, Any]] = []
        self.notes: list[dict[str, Any]] = []
        self.audience_changes: list[dict[str, Any]] = []
        self.end_pressed = False
        self._note: dict[str, Any] | None = None  # being typed

    def open(self, view: Messages) -> None:
        if self.reader.open():
            view.message(HELP)

    def close(self) -> None:
        self.reader.close()

    def poll(self, frame: int, time_s: float, view: Messages) -> bool:
        """Take the keys pressed since the last frame; True when a mark, a note or an
        audience change was added (the sidecar is then written, so that it is on disk
        should the run be killed)."""
        added = False
        for key in self.reader.read():
            if self._note is not None:
                added = self._type(key, view) or added
            elif key == MARK_KEY:
                self.marks.append({"frame": frame, "time_s": time_s})
                view.message(f"mark {len(self.marks)} at {time_s:.1f} s (frame {frame})")
                added = True
            elif key == NOTE_KEY:
                self._note = {"frame": frame, "time_s": time_s, "text": ""}
                view.message("note: type it, Enter to keep it, Esc to drop it")
            elif key.isdigit():
                self.audience = int(key)
                change = {"frame": frame, "time_s": time_s, "audience": self.audience}
                self.audience_changes.append(change)
                view.message(f"audience: {self.audience}")
                added = True
            elif key == END_KEY:
                self.end_pressed = True
        return added

    def _type(self, key: str, view: Messages) -> bool:
        assert self._note is not None
        if key in ENTER:
            self.notes.append(self._note)
            view.message(f"note at {self._note['time_s']:.1f} s kept: {self._note['text']}")
            self._note = None
            return True
        if key == ESCAPE:
            self._note = None
            view.message("note dropped")
        elif key in BACKSPACE:
            self._note["text"] = self._note["text"][:-1]
        elif key.isprintable():
            self._note["text"] += key
        return False

    def typing(self) -> str:
        """The note being typed, for the live panel ("" when none is)."""
        return "" if self._note is None else f"note: {self._note['text']}_"

    def record(self) -> dict[str, Any]:
        """The sidecar's fields."""
        return {"marks": self.marks, "notes": self.notes, "audience_changes": self.audience_changes}
