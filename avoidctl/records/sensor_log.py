"""A log of several sensors read again: its ``distance_raw_cm_1..N`` columns (each
sensor's raw reading, as the live loop logged them) fused by the profile's ``sensors``
section, so that replay feeds the step the very readings the run did, and writes the
per-sensor columns back: a multi-sensor log replays to the same bytes, and under another
fusion or calibration (``--set sensors.fusion=median``) to what that would have done.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import opened
from avoidctl.records.distance_log import Block, DistanceLog
from avoidctl.records.log_blocks import MISSING
from avoidctl.step.fusion import Fusion

EACH = "distance_raw_cm_"


def sensor_count(names: list[str]) -> int | None:
    """How many per-sensor columns a header holds (``distance_raw_cm_1`` on), or None."""
    count = 0
    while f"{EACH}{count + 1}" in names:
        count += 1
    return count or None


@dataclass(frozen=True)
class FusedLog:
    """A distance log whose readings are its sensors' fused (``blocks`` as DistanceLog's,
    each Block with its ``each``)."""

    log: DistanceLog
    fusion: Fusion
    indices: tuple[int, ...]

    @property
    def count(self) -> int:
        return len(self.indices)

    @property
    def path(self) -> Path:
        return self.log.path

    def blocks(self, size: int | None = None) -> Iterator[Block]:
        raw = self._each(size or 1 << 16)
        for block in self.log.blocks(size):
            each = next(raw)
            yield replace(block, readings=self.fusion.fuse(each), each=each)

    def _each(self, size: int) -> Iterator[np.ndarray]:
        """The per-sensor cells, ``size`` rows at a time (as the log's blocks are cut)."""
        with opened(self.log.path, "log") as handle:
            rows = csv.reader(self.log.used_lines(handle))
            next(rows)
            chunk: list[list[float]] = []
            for row in filter(None, rows):
                try:
                    chunk.append([_cell(row[i]) for i in self.indices])
                except (ValueError, IndexError):
                    raise InputError(
                        Problem(
                            "expected each sensor's reading: a number of cm, or blank",
                            source=str(self.log.path),
                            line=rows.line_num,
                            field=f"{EACH}1..{self.count}",
                        )
                    ) from None
                if len(chunk) == size:
                    yield np.array(chunk)
                    chunk = []
            if chunk:
                yield np.array(chunk)


def _cell(text: str) -> float:
    value = math.nan if text.strip().lower() in MISSING else float(text)
    if math.isinf(value) or value < 0:
        raise ValueError(text)
    return value


def fused(log: DistanceLog, fusion: Fusion | None) -> DistanceLog | FusedLog:
    """The log with its sensors fused by ``fusion`` when both have several sensors; the
    log as it is when either has one (its ``distance_raw_cm``, as always). A log of
    another number of sensors than the profile's is an error."""
    if fusion is None:
        return log
    with opened(log.path, "log") as handle:
        names = [name.strip().lower() for name in next(csv.reader(handle))]
    count = sensor_count(names)
    if count is None:
        return log
    if count != fusion.count:
        raise InputError(
            Problem(
                f"the log has {count} sensors' readings ({EACH}1..{count}) but the profile's "
                f"sensors section has {fusion.count}",
                source=str(log.path),
                line=1,
            )
        )
    return FusedLog(log, fusion, tuple(names.index(f"{EACH}{k}") for k in range(1, count + 1)))
