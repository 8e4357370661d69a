"""A long log's blocks read in a second process while the step runs on the ones before.

Reading is most of a long replay's time (a float() per cell), and the step cannot start a
block before it is read; on two cores the two overlap. The blocks are the very ones the
log's ``blocks`` gives, in order, and a problem reading it is raised at the block where
it was met, as reading inline raises it. A short log is read inline: starting a process
costs more than the overlap gives.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from multiprocessing.process import BaseProcess
from multiprocessing.queues import Queue
from multiprocessing.synchronize import Event
from pathlib import Path
from queue import Empty
from typing import Protocol

from avoidctl.analysis.child_process import (
    WAIT_S,
    ParentGone,
    child_process_context,
    put_for_parent,
    wait_for_parent,
)
from avoidctl.analysis.distance_log import Block
from avoidctl.errors import InputError, Problem

READ_AHEAD_BYTES = 4 << 20  # about 300,000 rows of time_s,distance_cm: 0.1 s of reading
QUEUED_BLOCKS = 4  # bounds the memory held by blocks on their way


class BlockSource(Protocol):
    """A log that streams its blocks (a DistanceLog, a FusedLog)."""

    @property
    def path(self) -> Path: ...

    def blocks(self, size: int | None = None) -> Iterator[Block]: ...


Item = Block | Exception | None  # a block, what ended the reading (an InputError), the end


def read_ahead(log: BlockSource, size: int) -> Iterator[Block]:
    """``log.blocks(size)``, read one process ahead when the log is long and there is a
    second core. The reader stops when this generator is closed or dropped."""
    if (os.cpu_count() or 1) < 2 or log.path.stat().st_size < READ_AHEAD_BYTES:
        yield from log.blocks(size)
        return
    context = child_process_context()
    items: Queue[Item] = context.Queue(QUEUED_BLOCKS)
    done = context.Event()
    reader = context.Process(target=_read, args=(log, size, items, done, os.getpid()), daemon=True)
    reader.start()
    try:
        while (item := _next(items, reader, log.path)) is not None:
            if isinstance(item, Exception):
                raise item
            yield item
    finally:
        done.set()
        items.cancel_join_thread()
        reader.terminate()
        reader.join()
        items.close()


def _next(items: Queue[Item], reader: BaseProcess, path: Path) -> Item:
    """The next item, waiting while the reader lives."""
    while True:
        try:
            return items.get(timeout=WAIT_S)
        except Empty:
            if not reader.is_alive():
                raise InputError(
                    Problem("the log reader stopped before the end", source=str(path))
                ) from None


def _read(log: BlockSource, size: int, items: Queue[Item], done: Event, parent: int) -> None:
    """The reader's process: every block in turn, then None (or what stopped it: an
    InputError naming the line, an OSError reading the file), to be raised in the replay
    as reading inline would raise it; then it waits until the replay has them all, as
    its queue is flushed only while someone reads. Ctrl-C is the replay's to handle (it
    stops this process); if the replay is gone (killed), so is the point of reading."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        for item in _items(log, size):
            put_for_parent(items, item, parent)
        wait_for_parent(done, parent)
    except ParentGone:
        items.cancel_join_thread()


def _items(log: BlockSource, size: int) -> Iterator[Item]:
    try:
        yield from log.blocks(size)
    except Exception as exc:  # whatever it is, the replay raises it
        yield exc
        return
    yield None
