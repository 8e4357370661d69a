"""What keeps the loop's frames on time when the machine is busy, beyond absolute deadlines.

A Pi running a camera tracker or a recorder beside avoidctl is the normal case. Two things
then make a frame late: the scheduler giving the core to another process when the
loop's deadline comes (``--realtime`` asks for a real-time priority, so the loop goes
first), and Python's garbage collector running a full collection in the middle of a
frame (``FrameGc`` collects between frames instead). The precise final wait is the
ticker's own (``avoidctl.live.timing``).
"""

from __future__ import annotations

import gc
import os
import sys

FIFO_PRIORITY = 10  # modest: above every normal process, below the kernel's IRQ threads (50)
NICE = -5  # the fallback: ahead of normal processes (nice 0), not above the system's
GC_SLACK_S = 0.02  # collect only this far from the next deadline: far more than it takes
FULL_GC_EVERY = 600  # frames with slack between full collections: once a minute at 10 fps


def raise_priority(fifo_priority: int = FIFO_PRIORITY, nice: int = NICE) -> tuple[str, str | None]:
    """Give the calling thread real-time priority, or the best that is permitted: what
    was obtained (``"fifo:10"``, ``"nice:-5"``, ``"none"``) and, when it is not
    SCHED_FIFO, a one-line note saying why and what the run does instead.

    SCHED_FIFO runs the loop the moment its wait ends, ahead of every normal process;
    it needs root, CAP_SYS_NICE or an rtprio limit (``ulimit -r``). The loop sleeps most
    of each frame, and should it ever spin, the kernel still keeps 5 % of every second
    for the other processes (``sched_rt_runtime_us``). Children (a profile being reloaded)
    start at normal priority again (SCHED_RESET_ON_FORK): reading a YAML file is no
    real-time work. Without SCHED_FIFO, a negative nice value still puts the loop ahead
    of the other processes' time slices: as much of ``nice`` as is permitted."""
    if sys.platform == "linux":
        try:
            policy = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
            os.sched_setscheduler(0, policy, os.sched_param(fifo_priority))
        except OSError as exc:
            why = f"SCHED_FIFO not permitted ({exc.strerror or exc}: needs root or ulimit -r)"
        else:
            return f"fifo:{fifo_priority}", None
    else:
        why = f"SCHED_FIFO is Linux only ({sys.platform})"
    obtained = _raise_nice(nice)
    if obtained is None:
        return "none", f"--realtime: {why}, and no higher nice priority; normal priority"
    return f"nice:{obtained}", f"--realtime: {why}; running at nice {obtained} instead"


def _raise_nice(nice: int) -> int | None:
    """Lower the niceness by as much of ``-nice`` as is permitted: the niceness reached,
    or None when not even one step was allowed (or there is no nice, as on Windows)."""
    if not hasattr(os, "nice"):
        return None
    for step in range(nice, 0):
        try:
            return os.nice(step)
        except OSError:
            continue
    return None


class FrameGc:
    """Garbage collection between frames, never in one.

    CPython collects when the objects allocated outnumber those freed by a threshold, at
    whatever line that happens; a full collection walks every object the program holds
    (a run holds some 63,000: the profile, numpy, rich, pydantic; 30-40 ms of CPU on a
    2-core x86 machine, a third of a frame). At the start, start-up's objects are
    collected once and frozen (``gc.freeze``: never walked again) and automatic
    collection is off. Between frames, with slack before the next deadline, the loop
    calls ``between_frames``: it collects the young generations when CPython would have
    (about 0.01 ms), and once in a while everything not frozen (about 0.03 ms), so that
    cycles which outlive a few frames are freed too in a run of days. When the loop
    ends, however it ends, automatic collection is back on and the frozen objects are
    collected as usual again."""

    def __init__(self) -> None:
        self._slack_frames = 0

    def start(self) -> None:
        """Start-up is over: its garbage collected, what it keeps frozen, no automatic
        collection from here on."""
        gc.collect()
        gc.freeze()
        gc.disable()

    def stop(self) -> None:
        """The loop is over (call it in a ``finally``): automatic collection back on."""
        gc.enable()
        gc.unfreeze()

    def between_frames(self, slack_s: float) -> None:
        """Collect, if at least ``GC_SLACK_S`` is left before the next deadline and there
        is something to collect."""
        if slack_s < GC_SLACK_S:
            return
        self._slack_frames += 1
        if self._slack_frames % FULL_GC_EVERY == 0:
            gc.collect()
        elif gc.get_count()[0] >= gc.get_threshold()[0]:
            gc.collect(1)
