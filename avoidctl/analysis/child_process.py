"""Work taken off a process into a second one, and the rule each such helper keeps: it
never outlives the process that started it.

A process killed outright (SIGKILL, the out-of-memory killer) runs no handler, and a
helper blocked on a queue would wait for it forever: a forked helper holds both ends of
the queue's pipe, so no end-of-file ever comes. So a helper waits in short turns, each
time checking that its parent is still the one that started it (an orphan is given a
new parent).
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing.queues import Queue
from multiprocessing.synchronize import Event
from queue import Empty, Full
from typing import TypeVar

WAIT_S = 0.5  # how often a waiting helper looks whether its parent is still there

T = TypeVar("T")


def child_process_context() -> (
    multiprocessing.context.ForkContext | multiprocessing.context.SpawnContext
):
    """fork where there is one (a child starts in milliseconds, with what is loaded),
    spawn elsewhere: for work taken off a process that must keep its pace."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


class ParentGone(Exception):
    """The process that started this helper has ended without a word (it was killed)."""


def get_from_parent(queue: Queue[T], parent: int) -> T:
    """The next item the parent (pid ``parent``) put, however long it takes it, unless
    it is gone: ParentGone."""
    while True:
        try:
            return queue.get(timeout=WAIT_S)
        except Empty:
            if os.getppid() != parent:
                raise ParentGone from None


def put_for_parent(queue: Queue[T], item: T, parent: int) -> None:
    """Put ``item`` however long the parent (pid ``parent``) takes to make room, unless
    it is gone: ParentGone (then ``queue.cancel_join_thread()``, or this process waits
    at its exit to flush a queue no one reads)."""
    while True:
        try:
            queue.put(item, timeout=WAIT_S)
            return
        except Full:
            if os.getppid() != parent:
                raise ParentGone from None


def wait_for_parent(event: Event, parent: int) -> None:
    """Until the parent (pid ``parent``) sets ``event``, unless it is gone: ParentGone."""
    while not event.wait(WAIT_S):
        if os.getppid() != parent:
            raise ParentGone
