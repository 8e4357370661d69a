"""Profile edits during a run: checked once a second, loaded off the loop's thread, and
swapped in at a frame boundary only when the new file validates."""

from __future__ import annotations

import os
import threading

from avoidctl.config.pipeline import Pipeline, load
from avoidctl.errors import InputError


class ProfileWatcher:
    def __init__(self, pipeline: Pipeline, overrides: list[str]) -> None:
        self.path = pipeline.setup.loaded.path
        self.overrides = overrides
        self.relationship = pipeline.relationship
        self.dominance = pipeline.dominance
        self.calibration = (pipeline.params.scale, pipeline.params.offset_cm)
        self._mtime = self._stat()
        self._result: Pipeline | InputError | None = None
        self._lock = threading.Lock()
        self._busy = False

    def _stat(self) -> float:
        try:
            return os.stat(self.path).st_mtime
        except OSError:
            return 0.0

    def poll(self) -> None:
        """Start a reload in the background if the file changed (call about once a second)."""
        mtime = self._stat()
        if mtime == self._mtime or self._busy:
            return
        self._mtime = mtime
        self._busy = True
        threading.Thread(target=self._load, name="profile-reload", daemon=True).start()

    def _load(self) -> None:
        try:
            setup = load(str(self.path), self.overrides)
            result: Pipeline | InputError = Pipeline.build(
                setup, self.relationship, self.dominance, self.calibration
            )
        except InputError as exc:
            result = exc
        except Exception as exc:  # a file caught mid-write, for one; the next poll retries
            result = InputError(f"{self.path}: could not reload: {exc}")
        with self._lock:
            self._result = result
            self._busy = False

    def take(self) -> Pipeline | InputError | None:
        """The outcome of the last reload, once."""
        with self._lock:
            result, self._result = self._result, None
        return result
