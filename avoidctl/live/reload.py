"""Profile edits during a run: checked once a second, read and validated in a process of
their own, and handed to the loop only when the new file validates.

Parsing and validating hold Python's interpreter lock: in a thread, a large profile
stalled the loop for half a second. In a child process the loop keeps its 10 fps while a
reload is read (files over 1 MiB are refused unread), and only the finished pipeline
(a few kilobytes, unpickled in about a millisecond) comes back.
"""

from __future__ import annotations

import os
import time
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

from avoidctl.config.pipeline import Pipeline, load
from avoidctl.errors import InputError
from avoidctl.records.child_process import helper_started, one_way, start_helper
from avoidctl.step.names import Dominance, RelationshipChoice

RELOAD_TIMEOUT_S = 10.0


def _reload(
    reply: Connection,
    runs_end: Connection,
    path: str,
    overrides: list[str],
    relationship: RelationshipChoice,
    dominance: Dominance,
    calibration: tuple[float, float],
) -> None:
    """The child: the new pipeline, or why there is none, sent back once. Signals are the
    run's to handle: the run ends this process if it ends first."""
    helper_started(runs_end)
    try:
        result: Pipeline | InputError = Pipeline.build(
            load(path, overrides), relationship, dominance, calibration
        )
    except InputError as exc:
        result = exc
    except Exception as exc:  # a file caught mid-write, for one; the next poll retries
        result = InputError(f"{path}: could not reload: {exc}")
    reply.send(result)
    reply.close()


class ProfileWatcher:
    def __init__(self, pipeline: Pipeline, overrides: list[str]) -> None:
        self.path = pipeline.setup.loaded.path
        self.overrides = overrides
        self.relationship = pipeline.relationship
        self.dominance = pipeline.dominance
        self.calibration = (pipeline.params.scale, pipeline.params.offset_cm)
        self._mtime = self._stat()
        self._job: tuple[BaseProcess, Connection, float] | None = None

    def _stat(self) -> float:
        try:
            return os.stat(self.path).st_mtime
        except OSError:
            return 0.0

    def poll(self) -> None:
        """Start a reload in a child process if the file changed (call about once a
        second); one at a time."""
        mtime = self._stat()
        if mtime == self._mtime or self._job is not None:
            return
        self._mtime = mtime
        mine, theirs = one_way()
        process = start_helper(
            _reload,
            theirs,
            mine,
            str(self.path),
            self.overrides,
            self.relationship,
            self.dominance,
            self.calibration,
        )
        theirs.close()
        self._job = (process, mine, time.monotonic())

    def take(self) -> Pipeline | InputError | None:
        """The outcome of the last reload, once, when it is there; never waits."""
        if self._job is None:
            return None
        process, connection, started = self._job
        result: Pipeline | InputError | None = None
        if connection.poll():
            try:
                result = connection.recv()
            except EOFError:  # the child died without a word
                result = InputError(f"{self.path}: the reload stopped before it finished")
        elif not process.is_alive():
            result = InputError(f"{self.path}: the reload stopped before it finished")
        elif time.monotonic() - started > RELOAD_TIMEOUT_S:
            result = InputError(
                f"{self.path}: reading it took over {RELOAD_TIMEOUT_S:g} s; not reloaded"
            )
        if result is not None:
            self.close()
        return result

    def close(self) -> None:
        """End a reload still going (the run is over, or it took too long)."""
        if self._job is None:
            return
        process, connection, _ = self._job
        if process.is_alive():
            process.terminate()
        process.join(timeout=2.0)
        connection.close()
        self._job = None
