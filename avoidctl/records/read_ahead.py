"""A long log's blocks read in a second process while the step runs on the ones before.

Reading is most of a long replay's time (a float() per cell), and the step cannot start a
block before it is read; on two cores the two overlap. The blocks are the very ones the
log's ``blocks`` gives, in order, and a problem reading it is raised at the block where
it was met, as reading inline raises it. A short log is read inline: starting a process
costs more than the overlap gives. The reader is at most a block ahead (the pipe holds
one as it is sent), so memory stays bounded; neither process is left waiting on the
other, however the other ends (avoidctl.records.child_process).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Protocol

from avoidctl.errors import InputError, Problem
from avoidctl.records.child_process import (
    die_with_parent,
    helper_started,
    one_way,
    start_helper,
    stop_helper,
)
from avoidctl.records.distance_log import Block

READ_AHEAD_BYTES = 4 << 20  # about 300,000 rows of time_s,distance_cm: 0.1 s of reading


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
    receive, send = one_way()
    reader = None
    try:
        reader = start_helper(_read, log, size, send, receive, os.getpid())
        send.close()
        while (item := _next(receive, log.path)) is not None:
            if isinstance(item, Exception):
                raise item
            yield item
    finally:
        send.close()
        receive.close()
        if reader is not None:
            stop_helper(reader)


def _next(receive: Connection, path: Path) -> Item:
    try:
        item: Item = receive.recv()
    except (EOFError, OSError):
        raise InputError(
            Problem("the log reader stopped before the end", source=str(path))
        ) from None
    return item


def _read(
    log: BlockSource, size: int, send: Connection, parents_end: Connection, parent: int
) -> None:
    """The reader's process: every block in turn, then None, or what stopped it (an
    InputError naming the line, an OSError reading the file), to be raised in the replay
    as reading inline would raise it. If the replay is gone, so is the point of reading:
    it ends with it."""
    helper_started(parents_end)
    die_with_parent(parent)
    with contextlib.suppress(OSError):  # only a send fails so: _items keeps the rest
        for item in _items(log, size):
            send.send(item)


def _items(log: BlockSource, size: int) -> Iterator[Item]:
    try:
        yield from log.blocks(size)
    except Exception as exc:  # whatever it is, the replay raises it
        yield exc
        return
    yield None
