"""What a sequence of frames amounts to: the figures replay prints and sweep compares."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from avoidctl.step.model import AVOIDANCE, MASKED, PHASES, Frames, Phase
from avoidctl.step.rate import FRAME_S


@dataclass(frozen=True, slots=True)
class Avoidance:
    frame: int
    time_s: float
    motion: str
    intensity: float
    s: float

    def as_json(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "time_s": self.time_s,
            "motion": self.motion,
            "intensity": self.intensity,
            "s": self.s,
        }


@dataclass(slots=True)
class Summary:
    """Accumulates frames as the live loop (one at a time) and replay (a log at once) make them."""

    frames: int = 0
    first_time_s: float | None = None
    last_time_s: float = 0.0
    max_s: float = 0.0
    avoidances: list[Avoidance] = field(default_factory=list)  # shown
    felt: list[Avoidance] = field(default_factory=list)  # felt, shown or not
    masked: list[Avoidance] = field(default_factory=list)  # felt, held back, masked
    end_strain: float = 0.0  # the long-term strain after the last frame
    watched: bool = False  # someone watched at some frame
    phase_frames: dict[Phase, int] = field(default_factory=lambda: dict.fromkeys(Phase, 0))

    def add(self, times_s: np.ndarray, frames: Frames) -> None:
        """Consecutive frames (a live frame, or a log's) at their times."""
        if not len(frames):
            return
        self.frames += len(frames)
        if self.first_time_s is None:
            self.first_time_s = float(times_s[0])
        self.last_time_s = float(times_s[-1])
        self.max_s = max(self.max_s, float(frames.s.max()))
        self.end_strain = float(frames.strain[-1])
        self.watched = self.watched or bool(frames.audience.any())
        counts = np.bincount(frames.phase, minlength=len(PHASES)).tolist()
        for phase, count in zip(PHASES, counts, strict=True):
            self.phase_frames[phase] += count
        shown = frames.fired & (frames.phase == AVOIDANCE)
        new = _avoidances(times_s, frames, shown, AVOIDANCE, frames.intensity)
        self.avoidances += new
        if frames.felt_fired is frames.fired:  # nothing masked: felt as shown
            self.felt += new
            return
        held = frames.fired & (frames.phase == MASKED)
        self.masked += _avoidances(times_s, frames, held, MASKED, frames.intensity)
        felt = frames.felt_fired
        self.felt += _avoidances(times_s, frames, felt, AVOIDANCE, frames.felt_intensity)

    @property
    def duration_s(self) -> float:
        """From the first frame's start to the last frame's end."""
        if self.first_time_s is None:
            return 0.0
        return self.last_time_s - self.first_time_s + FRAME_S

    def phase_share(self) -> dict[str, float]:
        total = max(self.frames, 1)
        return {phase.value: count / total for phase, count in self.phase_frames.items()}

    def mean_intensity(self) -> float | None:
        if not self.avoidances:
            return None
        return sum(a.intensity for a in self.avoidances) / len(self.avoidances)

    def stats(self) -> dict[str, Any]:
        """The figures comparisons and sweeps report: the same numbers, one definition."""
        first = self.avoidances[0] if self.avoidances else None
        return {
            "first_avoid_frame": first.frame if first else None,
            "first_avoid_time_s": first.time_s if first else None,
            "avoid_count": len(self.avoidances),
            "mean_intensity": self.mean_intensity(),
            "endurance_share": self.phase_share()[Phase.endurance.value],
        }

    def as_json(self) -> dict[str, Any]:
        """The figures, the avoidances shown, then what was felt and what masked (the
        same as the shown ones when no audience changed anything)."""
        first_felt = self.felt[0] if self.felt else None
        return {
            "frames": self.frames,
            "duration_s": self.duration_s,
            "max_s": self.max_s,
            "phase_share": self.phase_share(),
            **self.stats(),
            "avoidances": [a.as_json() for a in self.avoidances],
            "felt_avoid_count": len(self.felt),
            "felt_first_avoid_frame": first_felt.frame if first_felt else None,
            "felt_first_avoid_time_s": first_felt.time_s if first_felt else None,
            "masked_count": len(self.masked),
            "end_strain": self.end_strain,
            "felt_avoidances": [a.as_json() for a in self.felt],
            "masked_avoidances": [a.as_json() for a in self.masked],
        }


def _avoidances(
    times_s: np.ndarray, frames: Frames, where: np.ndarray, code: int, intensity: np.ndarray
) -> list[Avoidance]:
    motion = frames.motion(code)
    return [
        Avoidance(
            frames.first + i, float(times_s[i]), motion, float(intensity[i]), float(frames.s[i])
        )
        for i in np.flatnonzero(where).tolist()
    ]
