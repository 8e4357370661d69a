"""Replay: the live loop's per-frame step over a recorded distance log, no hardware."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from avoidctl.log import DistanceLog, FrameWriter, frame_row
from avoidctl.model import Frame
from avoidctl.pipeline import Pipeline
from avoidctl.plots import Trace
from avoidctl.rate import FPS
from avoidctl.summary import Summary


def replay(
    pipeline: Pipeline,
    log: DistanceLog,
    out: Path | None = None,
    on_frame: Callable[[float, Frame], None] | None = None,
) -> Summary:
    """Run every reading through the pipeline; write the frame CSV to ``out`` when given.

    Frame times are the log's own ``time_s`` when it has them (a run log replays with its
    measured times), else frame * 0.1 s, so frame 7 is at 0.7 s as in the paper.
    """
    summary = Summary()
    state = pipeline.start()
    times = log.times_s
    writer = FrameWriter(out) if out is not None else None
    try:
        for i, raw in enumerate(log.readings):
            state, frame, command = pipeline.step(state, raw)
            time_s = times[i] if times is not None else frame.frame / FPS
            summary.add(time_s, frame)
            if on_frame is not None:
                on_frame(time_s, frame)
            if writer is not None:
                writer.write(frame_row(time_s, frame, command))
    finally:
        if writer is not None:
            writer.close()
    return summary


def trace(pipeline: Pipeline, log: DistanceLog, label: str) -> tuple[Summary, Trace]:
    """Replay a log and keep its columns for a figure."""
    frames: list[tuple[float, Frame]] = []
    summary = replay(pipeline, log, on_frame=lambda time_s, f: frames.append((time_s, f)))
    p = pipeline.params
    return summary, Trace(
        label=label,
        times_s=[t for t, _ in frames],
        distance_cm=[f.distance_cm for _, f in frames],
        n=[f.n for _, f in frames],
        s=[f.s for _, f in frames],
        phases=[f.phase.value for _, f in frames],
        intensity=[f.intensity for _, f in frames],
        tolerance=p.tolerance,
        max_dislike=p.max_dislike,
        personal_space_cm=p.personal_space_cm,
        avoidances=[(a.time_s, a.s, a.motion, a.intensity) for a in summary.avoidances],
    )
