"""Replay: the live loop's per-frame step over a recorded distance log, no hardware."""

from __future__ import annotations

from pathlib import Path

from avoidctl.log import DistanceLog, FrameWriter, frame_row
from avoidctl.pipeline import Pipeline
from avoidctl.rate import FPS
from avoidctl.summary import Summary


def replay(pipeline: Pipeline, log: DistanceLog, out: Path | None = None) -> Summary:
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
            if writer is not None:
                writer.write(frame_row(time_s, frame, command))
    finally:
        if writer is not None:
            writer.close()
    return summary
