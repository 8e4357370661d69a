"""Replay: the live loop's per-frame step over a recorded distance log, no hardware."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from avoidctl.analysis.distance_log import DistanceLog
from avoidctl.analysis.frame_log import BackgroundFrameWriter, FrameWriter
from avoidctl.analysis.plots import Trace
from avoidctl.analysis.summary import Summary
from avoidctl.config.pipeline import Pipeline
from avoidctl.step.model import PHASES, Frames
from avoidctl.step.rate import FPS

BLOCK_FRAMES = 1 << 16  # frames stepped and written at a time: bounded memory

Switches = Sequence[tuple[int, Pipeline]]
"""(frame, pipeline): from the frame after ``frame`` on, ``pipeline`` steps the log (a
run's hot reloads), in increasing order of frame."""


def replay(
    pipeline: Pipeline,
    log: DistanceLog,
    out: Path | None = None,
    on_frames: Callable[[np.ndarray, Frames], None] | None = None,
    switches: Switches = (),
) -> Summary:
    """Run every reading through the pipeline; write the frame CSV to ``out`` when given.

    Frame times are the log's own ``time_s`` when it has them (a run log replays with its
    measured times), else frame * 0.1 s, so frame 7 is at 0.7 s as in the paper. The log
    goes through in blocks, each continuing from the state the one before left, which
    gives the very frames a frame-by-frame pass would. At each of the ``switches`` a
    block ends and the next pipeline goes on from that state, as the live loop swaps a
    reloaded pipeline in after a frame.
    """
    summary = Summary()
    state = pipeline.start()
    readings = log.readings
    writer: FrameWriter | BackgroundFrameWriter | None = None
    if out is not None:
        long = len(readings) > BLOCK_FRAMES and (os.cpu_count() or 1) > 1
        writer = BackgroundFrameWriter(out) if long else FrameWriter(out)
    try:
        for pipe, start, stop in _blocks(pipeline, switches, len(readings)):
            block = readings[start:stop]
            state, frames, commands = pipe.advance(state, block)
            times = (
                np.array(log.times_s[start : start + len(block)])
                if log.times_s is not None
                else np.arange(frames.first, frames.first + len(block)) / FPS
            )
            summary.add(times, frames)
            if on_frames is not None:
                on_frames(times, frames)
            if writer is not None:
                writer.write(times, frames, commands)
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    if writer is not None:
        writer.close()
    return summary


def _blocks(
    pipeline: Pipeline, switches: Switches, count: int
) -> Iterator[tuple[Pipeline, int, int]]:
    """(pipeline, start, stop) of each block of a log of ``count`` readings: at most
    BLOCK_FRAMES long, and ending at every switch."""
    pipes = [pipeline, *(pipe for _, pipe in switches)]
    starts = [0, *(min(max(frame, 0), count) for frame, _ in switches)]
    for pipe, begin, end in zip(pipes, starts, [*starts[1:], count], strict=True):
        for start in range(begin, end, BLOCK_FRAMES):
            yield pipe, start, min(start + BLOCK_FRAMES, end)


def trace(
    pipeline: Pipeline, log: DistanceLog, label: str, switches: Switches = ()
) -> tuple[Summary, Trace]:
    """Replay a log and keep its columns for a figure (the thresholds drawn are the first
    pipeline's)."""
    blocks: list[tuple[np.ndarray, Frames]] = []
    summary = replay(
        pipeline,
        log,
        on_frames=lambda times, frames: blocks.append((times, frames)),
        switches=switches,
    )
    p = pipeline.params
    return summary, Trace(
        label=label,
        times_s=[t for times, _ in blocks for t in times.tolist()],
        distance_cm=[d for _, f in blocks for d in f.distance_cm.tolist()],
        n=[x for _, f in blocks for x in f.n.tolist()],
        s=[x for _, f in blocks for x in f.s.tolist()],
        phases=[PHASES[code].value for _, f in blocks for code in f.phase.tolist()],
        intensity=[x for _, f in blocks for x in f.intensity.tolist()],
        tolerance=p.tolerance,
        max_dislike=p.max_dislike,
        personal_space_cm=p.personal_space_cm,
        avoidances=[(a.time_s, a.s, a.motion, a.intensity) for a in summary.avoidances],
    )
