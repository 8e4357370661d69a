"""Work taken off a process into a helper process, and how neither is left waiting on
the other.

Each direction is its own one-way pipe, and each process closes the end it does not use
as soon as the helper has started: a process that dies, however (SIGKILL, the
out-of-memory killer), then closes its ends, and the other side's next read ends (EOF)
or write fails (EPIPE) at once, even in the middle of a message. A queue would not do:
a forked helper holds both ends of its pipe, and its feeder thread can wait forever at
exit. Ctrl-C is the parent's to handle (it stops the helper): it is held back while the
helper is forked, so none reaches the helper before it starts ignoring it.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

HOLD = hasattr(signal, "pthread_sigmask")  # not on Windows
PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies


def child_process_context() -> (
    multiprocessing.context.ForkContext | multiprocessing.context.SpawnContext
):
    """fork where there is one (a child starts in milliseconds, with what is loaded),
    spawn elsewhere: for work taken off a process that must keep its pace."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def one_way() -> tuple[Connection, Connection]:
    """(the end that receives, the end that sends) of a new pipe."""
    receive, send = child_process_context().Pipe(duplex=False)
    return receive, send


def start_helper(target: Callable[..., None], *args: Any) -> BaseProcess:
    """``target(*args)`` in a daemon helper process, with Ctrl-C held back until the helper
    ignores it (``helper_started``). A Ctrl-C that came meanwhile is raised here, after
    the start: the caller stops the helper as for any other."""
    process = child_process_context().Process(target=target, args=args, daemon=True)
    with _sigint_held():
        process.start()
    return process


def helper_started(*parents_ends: Connection) -> None:
    """First thing in a helper: ignore Ctrl-C, let SIGTERM end it (whatever handler the
    parent had: ``stop_helper`` sends it), and close the copies of the parent's pipe ends
    that came with the fork, so that the parent's death is this one's EOF or EPIPE."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if HOLD:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    for end in parents_ends:
        end.close()


def die_with_parent(parent: int) -> None:
    """For a helper that keeps no file: on Linux, have the kernel end it the moment its
    parent (pid ``parent``) dies, even while it computes and touches no pipe (a reader
    rescanning a long log to name an error's line). Elsewhere the pipes alone end it,
    at its next read or write."""
    if sys.platform != "linux":
        return
    import ctypes

    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it died before that took hold
        os._exit(0)


def stop_helper(process: BaseProcess) -> None:
    """Stop the helper now, if it was started, and wait for it to be gone."""
    if process.pid is not None:
        process.terminate()
        process.join()


@contextmanager
def _sigint_held() -> Iterator[None]:
    if not HOLD:
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
