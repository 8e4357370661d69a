"""The signals that stop a run, and what they leave for the loop to act on."""

from __future__ import annotations

import signal
from collections.abc import Callable
from types import FrameType
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
Handlers = dict[signal.Signals, Callable[[int, FrameType | None], Any] | int | None]


class Stop:
    """Set by Ctrl-C, SIGTERM, SIGHUP (a closed terminal, an SSH drop) or SIGQUIT: the loop
    ends at the next frame boundary and the run stops as for any other end, arm to
    neutral; the exit status is 128 + the signal's number (130, 143, 129, 131)."""

    def __init__(self) -> None:
        self.code: int | None = None
        self.reason = ""

    def __call__(self, signum: int, _frame: FrameType | None) -> None:
        self.code = 128 + signum
        self.reason = signal.Signals(signum).name

    def catch(self) -> Handlers:
        """Take the stop signals, leaving a hang-up that ``nohup`` set to be ignored
        ignored (the run goes on); the handlers before, to restore."""
        return {sig: signal.signal(sig, self) for sig in STOP_SIGNALS if _not_ignored(sig)}

    @staticmethod
    def restore(previous: Handlers) -> None:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _not_ignored(sig: signal.Signals) -> bool:
    return not (sig == signal.SIGHUP and signal.getsignal(sig) == signal.SIG_IGN)
