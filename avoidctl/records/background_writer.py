"""A frame log written by a helper process: a long replay computes its next blocks of
frames while the last ones are printed, which on two cores takes most of the printing
out of its time. The file is the same to the byte; a problem writing it is raised in
the replay, at ``close``. Neither process is left waiting on the other, however the
other ends (avoidctl.records.child_process)."""

from __future__ import annotations

import contextlib
import errno
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from avoidctl.errors import InputError, Problem
from avoidctl.records.child_process import helper_started, one_way, start_helper, stop_helper
from avoidctl.records.frame_log import FrameWriter, partial_path
from avoidctl.step.envelope import Commands
from avoidctl.step.model import Frames

Block = tuple[np.ndarray, Frames, Commands, np.ndarray | None]
CLOSED_PIPE = "closed pipe"  # the writer's word for a reader of the frame log that went away
Outcome = Problem | str | None


class BackgroundFrameWriter:
    """FrameWriter's ``write``, ``close`` and ``discard``, the writing done by a helper."""

    def __init__(self, path: Path, sensors: int | None = None) -> None:
        self.path = path
        blocks_in, self._blocks = one_way()
        self._outcome, outcome_out = one_way()
        self._process = start_helper(
            _write_blocks, path, sensors, blocks_in, outcome_out, (self._blocks, self._outcome)
        )
        blocks_in.close()
        outcome_out.close()

    def write(
        self,
        times_s: np.ndarray,
        frames: Frames,
        commands: Commands,
        each: np.ndarray | None = None,
    ) -> None:
        with contextlib.suppress(OSError):  # the writer is gone: close() says so
            self._blocks.send((times_s, frames, commands, each))

    def close(self) -> None:
        """Wait for every block to be written; raise what went wrong, if anything did.
        Interrupted (Ctrl-C), it discards the file."""
        try:
            try:
                self._blocks.send(None)
                problem: Outcome = self._outcome.recv()
            except (EOFError, OSError):
                problem = Problem("the frame log writer stopped before the end")
            self._process.join()
        except BaseException:
            self.discard()
            raise
        self._blocks.close()
        self._outcome.close()
        if problem == CLOSED_PIPE:  # sent across the pipe: equal, not the same object
            raise BrokenPipeError(errno.EPIPE, "the frame log's reader is gone")
        if isinstance(problem, Problem):
            raise InputError(problem)

    def discard(self) -> None:
        """Stop at once, keeping nothing (the replay itself failed or was interrupted)."""
        stop_helper(self._process)
        self._blocks.close()
        self._outcome.close()
        partial_path(self.path).unlink(missing_ok=True)


def _write_blocks(
    path: Path,
    sensors: int | None,
    blocks: Connection,
    outcome: Connection,
    parents_ends: tuple[Connection, Connection],
) -> None:
    """The writer's process: blocks in, until None; then the first problem met (or None)
    out. After a problem it still takes every block, so that no send waits. If the replay
    is gone (its end of the pipe closed), so is the point of writing: the partial file is
    removed."""
    helper_started(*parents_ends)
    problem: Outcome = None
    writer: FrameWriter | None = None
    try:
        writer = FrameWriter(path, sensors)
    except InputError as exc:
        problem = exc.problems[0]
    while True:
        try:
            block = blocks.recv()
        except (EOFError, OSError):  # the replay died
            if writer is not None:
                writer.discard()
            return
        if block is None:
            break
        if writer is not None and problem is None:
            problem = _outcome_of(writer.write, *block)
    if writer is not None and problem is None:
        problem = _outcome_of(writer.close)
    if writer is not None and problem is not None:
        writer.discard()
    with contextlib.suppress(OSError):  # the replay is gone: nobody to tell
        outcome.send(problem)


def _outcome_of(call: Callable[..., None], *args: Any) -> Outcome:
    try:
        call(*args)
    except InputError as exc:
        return exc.problems[0]
    except BrokenPipeError:
        return CLOSED_PIPE
    return None
