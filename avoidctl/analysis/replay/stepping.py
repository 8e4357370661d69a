"""Replay: the live loop's per-frame step over a recorded distance log, no hardware."""

from __future__ import annotations

import os
from collections.abc import Callable, Generator, Sequence
from pathlib import Path

import numpy as np

from avoidctl.analysis.figures.trace import Trace
from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.pipeline import Pipeline
from avoidctl.config.sensors import fusion_of
from avoidctl.records.background_writer import BackgroundFrameWriter
from avoidctl.records.distance_log import DistanceLog
from avoidctl.records.frame_log import FrameWriter
from avoidctl.records.read_ahead import read_ahead
from avoidctl.records.sensor_log import FusedLog, fused
from avoidctl.step.expression import audience_weight, public_threshold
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
    check_length: Callable[[int], None] | None = None,
    audience: int | None = None,
    start_strain: float = 0.0,
) -> Summary:
    """Run every reading through the pipeline; write the frame CSV to ``out`` when given.

    Frame times are the log's own ``time_s`` when it has them (a run log replays with its
    measured times), else frame * 0.1 s, so frame 7 is at 0.7 s as in the paper. The log is
    read and stepped in blocks, each continuing from the state the one before left, which
    gives the very frames a frame-by-frame pass would, in memory that does not grow with
    the log's length. At each of the ``switches`` a
    block ends and the next pipeline goes on from that state, as the live loop swaps a
    reloaded pipeline in after a frame. ``check_length(frames)``, once the log is read to
    its end, may refuse it (a run's sidecar that says another length): then, as on any
    error, ``out`` is not written. ``audience``: the people watching for the whole log
    (else its ``audience`` column, else nobody); ``start_strain``: the long-term strain
    the run started from (its sidecar's ``person``). Joint targets (the motion generator
    and the envelope) are computed only for ``out``, the one consumer of them here; the
    frames and the summary are the same either way.
    """
    summary = Summary()
    state = pipeline.start(start_strain)
    writer: FrameWriter | BackgroundFrameWriter | None = None
    source = fused(log, fusion_of(pipeline.setup.loaded.profile.sensors))  # several sensors
    sensors = source.count if isinstance(source, FusedLog) else None
    pieces = _pieces(pipeline, switches, source, ahead=out is None)
    try:
        for pipe, readings, times_s, watching, each in pieces:
            if audience is not None:
                watching = np.full(len(readings), audience)
            if out is None:  # nothing consumes joint targets: the model's stages alone
                state, frames = pipe.step.feel(state, readings, watching)
            else:
                state, frames, commands = pipe.advance(state, readings, watching)
            times = (
                times_s
                if times_s is not None
                else np.arange(frames.first, frames.first + len(readings)) / FPS
            )
            summary.add(times, frames)
            if on_frames is not None:
                on_frames(times, frames)
            if out is not None and writer is None:  # a log of many blocks: in a process
                long = len(readings) == BLOCK_FRAMES and (os.cpu_count() or 1) > 1
                writer = BackgroundFrameWriter(out, sensors) if long else FrameWriter(out, sensors)
            if writer is not None:
                writer.write(times, frames, commands, each)
        if check_length is not None:
            check_length(summary.frames)
        if writer is not None:
            writer.close()
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    finally:
        pieces.close()  # and with it a reader process, now (not when the frames are dropped)
    return summary


Piece = tuple[Pipeline, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]


def _pieces(
    pipeline: Pipeline, switches: Switches, log: DistanceLog | FusedLog, *, ahead: bool
) -> Generator[Piece, None, None]:
    """(pipeline, readings, times, audience, each sensor's) of each piece of the log in
    turn: its blocks of at most BLOCK_FRAMES, each cut again at every switch. ``ahead``:
    a long log read by a second process (not while one writes the frames: on two cores
    the writer's work and the step's fill them, and a third process slows both)."""
    pipe = pipeline
    waiting = list(switches)
    done = 0
    blocks = read_ahead(log, BLOCK_FRAMES) if ahead else log.blocks(BLOCK_FRAMES)
    for block in blocks:
        at, size = 0, len(block.readings)
        while at < size:
            while waiting and waiting[0][0] <= done:
                pipe = waiting.pop(0)[1]
            stop = size if not waiting else min(size, at + waiting[0][0] - done)
            times = None if block.times_s is None else block.times_s[at:stop]
            watching = None if block.audience is None else block.audience[at:stop]
            each = None if block.each is None else block.each[at:stop]
            yield pipe, block.readings[at:stop], times, watching, each
            done += stop - at
            at = stop


def trace(
    pipeline: Pipeline,
    log: DistanceLog,
    label: str,
    switches: Switches = (),
    check_length: Callable[[int], None] | None = None,
    audience: int | None = None,
    start_strain: float = 0.0,
) -> tuple[Summary, Trace]:
    """Replay a log and keep its columns for a figure (the thresholds drawn are the first
    pipeline's)."""
    blocks: list[tuple[np.ndarray, Frames]] = []
    summary = replay(
        pipeline,
        log,
        on_frames=lambda times, frames: blocks.append((times, frames)),
        switches=switches,
        check_length=check_length,
        audience=audience,
        start_strain=start_strain,
    )
    p = pipeline.params
    public: list[float] = []
    if p.expression is not None and summary.watched:
        ex = p.expression
        for _, f in blocks:
            weight = audience_weight(ex, f.audience)
            public.extend(public_threshold(ex, f.tolerance_eff, weight).tolist())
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
        felt_phases=[PHASES[code].value for _, f in blocks for code in f.felt_phase.tolist()],
        strain=[x for _, f in blocks for x in f.strain.tolist()],
        tolerance_eff=[x for _, f in blocks for x in f.tolerance_eff.tolist()],
        tolerance_public=public,
    )
