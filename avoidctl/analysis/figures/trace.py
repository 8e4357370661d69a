"""One replay's frames as columns: what the figures of a log draw."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Trace:
    """One replay's frames, as columns, for plotting."""

    label: str
    times_s: list[float]
    distance_cm: list[float]
    n: list[float]
    s: list[float]
    phases: list[str]
    intensity: list[float]
    tolerance: float
    max_dislike: float
    personal_space_cm: float
    avoidances: list[tuple[float, float, str, float]]  # time, s, motion, intensity
    felt_phases: list[str] = field(default_factory=list)  # as felt (phases: as shown)
    strain: list[float] = field(default_factory=list)
    tolerance_eff: list[float] = field(default_factory=list)
    tolerance_public: list[float] = field(default_factory=list)  # raised by an audience
