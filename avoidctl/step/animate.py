"""Motion generation: from each frame's phase and intensity to a joint target, continuously.

Endurance: target = neutral + amplitude * offset(tau), the loop's clock tau running at a
tempo set by the intensity; the amplitude is s/e_th itself, from the first frame of
endurance (the paper: intensity proportional to s/e_th). Avoidance: its keyframes play
once, time-scaled by its speed (set by s/e_max), then it returns to neutral or into the
endurance it interrupted. The relationship's amplitude gain scales both motions' offsets,
its speed gain the avoidance's speed.

Whenever the source of the target changes with the arm away from neutral (an avoidance
takes over, the robot goes idle, endurance resumes while the arm is still on its way back)
the output cross-fades from where the arm was to the new trajectory. An endurance that
starts with the arm at rest at neutral needs none: its loop starts at neutral, so it is
shown at its full intensity at once. The envelope (``max_step_deg``, the speed caps and
the limits) bounds every step whatever the motion asks: a jump in s is at most a step of
``max_step_deg`` of the arm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from avoidctl.step.clocks import Clocks, Held, run_clocks
from avoidctl.step.curve import ZERO, Curve, Joints, frames_for, min_jerk
from avoidctl.step.envelope import Command, Commands, Envelope
from avoidctl.step.model import AVOIDANCE, ENDURANCE, IDLE, MASKED, PHASES, Frame, Frames, Phase

BLEND_S = 0.5
TEMPO_ONLY_FULL_AT = 0.25  # a tempo-only motion fades in up to a quarter of e_th


@dataclass(frozen=True, slots=True)
class Endurance:
    curve: Curve
    scales_amplitude: bool
    tempo_range: tuple[float, float]
    speed_pct: int
    amplitude_gain: float
    approaches_person: bool

    def tempos(self, amplitude: np.ndarray) -> np.ndarray:
        """The loop's tempo at each amplitude: from the low end at 0 to the high at 1."""
        lo, hi = self.tempo_range
        rates: np.ndarray = lo + (hi - lo) * np.minimum(amplitude, 1.0)
        return rates

    def tempo(self, amplitude: float) -> float:
        return float(self.tempos(np.array([amplitude]))[0])

    def offsets(self, tau: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """Intensity (s/e_th) times the looped offset (times the relationship's gain), a
        row per frame. A motion whose intensity scales only its tempo still fades in from
        neutral, reaching its full amplitude at a quarter of e_th, so intensity 0 is always
        the neutral pose."""
        level = np.minimum(amplitude, 1.0)
        if not self.scales_amplitude:
            level = np.minimum(level / TEMPO_ONLY_FULL_AT, 1.0)
        scale = self.amplitude_gain * level
        rows: np.ndarray = scale[:, None] * self.curve.sample_looped(tau)
        return rows


@dataclass(frozen=True, slots=True)
class Avoidance:
    curve: Curve
    speed_min: int
    speed_max: int
    speed_gain: float
    speed_cap: int
    approaches_person: bool
    return_to_endurance: bool
    return_s: float
    amplitude_gain: float

    def speed(self, intensity: float) -> int:
        """s/e_max mapped onto the speed range, times the relationship's gain, capped."""
        raw = (
            self.speed_min + (self.speed_max - self.speed_min) * min(intensity, 1.0)
        ) * self.speed_gain
        return max(1, min(round(raw), self.speed_cap))

    def time_scale(self, intensity: float) -> float:
        """Playback rate: 1 at the nominal top speed, slower in proportion to the speed."""
        return self.speed(intensity) / self.speed_max

    def frames(self, intensity: float) -> int:
        """How many frames the action plays at this intensity, return included."""
        return frames_for((self.curve.end_s + self.return_s) / self.time_scale(intensity))

    def offsets(self, t: np.ndarray, endurance: np.ndarray) -> np.ndarray:
        """The action at its clock ``t`` (times the relationship's amplitude gain, as the
        endurance is), a row per frame; after its last keyframe it eases back to neutral,
        or into ``endurance``, the motion it interrupted."""
        g = self.amplitude_gain
        end = self.curve.end_s
        rows: np.ndarray = g * self.curve.sample(t)
        back = t > end
        if back.any():
            w = min_jerk(np.minimum((t[back] - end) / self.return_s, 1.0))
            last = g * self.curve.sample(np.array([end]))[0]
            dest = endurance[back] if self.return_to_endurance else np.zeros((len(w), 1))
            rows[back] = last + (dest - last) * w[:, None]
        return rows


@dataclass(frozen=True, slots=True)
class Pose:
    """The animation's state between frames."""

    offset: tuple[float, ...] = ZERO
    sent: Joints | None = None
    source: Phase = Phase.idle
    tau: float = 0.0
    amplitude: float = 0.0
    avoid_t: float = 0.0
    avoid_scale: float = 1.0
    avoid_speed: int = 1
    blend_from: tuple[float, ...] = ZERO
    blend_left: int = 0


@dataclass(frozen=True, slots=True)
class Animator:
    neutral: Joints
    envelope: Envelope
    endurance: Endurance
    avoidance: Avoidance
    neutral_speed: int
    masked: Avoidance | None = None  # the one-shot shown for an avoidance held back

    def action(self, code: int) -> Avoidance:
        """The one-shot a phase code plays: the avoidance, or the masked one."""
        if code == MASKED:
            assert self.masked is not None, "a masked phase needs a masked motion"
            return self.masked
        return self.avoidance

    def start(self) -> Pose:
        return Pose(sent=self.neutral)

    def play(self, pose: Pose, frames: Frames) -> tuple[Pose, Commands]:
        """The targets for consecutive frames, from the pose the last frame left.

        The clocks go frame by frame (each depends on the one before); the offsets they
        select, the cross-fades and the targets are computed for all frames at once, and
        the envelope bounds every step.
        """
        count = len(frames)
        if not count:
            return pose, Commands(np.empty((0, 6)), np.empty(0, dtype=np.int64))
        clocks = self.clocks(pose, frames)
        phase = frames.phase
        wanted = np.zeros((count, 6))
        moving = phase != IDLE
        endurance = self.endurance.offsets(clocks.tau[moving], clocks.amplitude[moving])
        enduring = phase[moving] == ENDURANCE
        rows = np.where(enduring[:, None], endurance, 0.0)
        for code in (AVOIDANCE, MASKED):
            acting = phase[moving] == code
            if acting.any():
                rows[acting] = self.action(code).offsets(
                    clocks.avoid_t[moving][acting], endurance[acting]
                )
        wanted[moving] = rows
        blend_from = self._cross_fade(pose, clocks, wanted)
        av = phase >= AVOIDANCE  # an avoidance or a masked one: a one-shot plays
        speeds = np.where(
            av,
            clocks.avoid_speed,
            np.where(phase == ENDURANCE, self.endurance.speed_pct, self.neutral_speed),
        ).astype(float)
        approaching = np.where(
            phase == MASKED,
            self.masked is not None and self.masked.approaches_person,
            np.where(av, self.avoidance.approaches_person, self.endurance.approaches_person),
        )
        commands = self.envelope.enforce_all(
            np.array(self.neutral) + wanted,
            pose.sent if pose.sent is not None else self.neutral,
            speeds,
            approaching & moving,
        )
        end = clocks.held
        next_pose = replace(
            pose,
            source=PHASES[end.source],
            tau=end.tau,
            amplitude=end.amplitude,
            avoid_t=end.avoid_t,
            avoid_scale=end.avoid_scale,
            avoid_speed=end.avoid_speed,
            blend_left=end.blend_left,
            offset=tuple(wanted[-1].tolist()),
            sent=commands.command(count - 1).target,
            blend_from=blend_from,
        )
        return next_pose, commands

    def clocks(self, pose: Pose, frames: Frames) -> Clocks:
        """The clocks of ``frames`` from ``pose`` (avoidctl.step.clocks); the pose after
        them is ``clocks.held``'s."""
        source = PHASES.index(pose.source)
        held = Held(
            source,
            pose.tau,
            pose.amplitude,
            pose.avoid_t,
            pose.avoid_scale,
            pose.avoid_speed,
            pose.blend_left,
        )
        # the wanted target is neutral and no cross-fade is under way: an endurance
        # starting now starts where its loop does, and is shown at once, without a fade
        at_rest = source == IDLE and not pose.blend_left and pose.offset == ZERO
        return run_clocks(
            held,
            at_rest,
            (frames.phase, frames.fired, frames.intensity),
            self.endurance.tempos,
            self.action,
            frames_for(BLEND_S),
        )

    @staticmethod
    def _cross_fade(pose: Pose, clocks: Clocks, wanted: np.ndarray) -> tuple[float, ...]:
        """Blend ``wanted`` in place from where the arm was at each fade's start (a fade
        carried over from before these frames blends from ``pose.blend_from``); returns
        the last fade's origin."""
        origin = pose.blend_from
        starts = clocks.fades
        if pose.blend_left and (not starts or starts[0] > 0):
            starts = [-1, *starts]
        for k, start in enumerate(starts):
            first = max(start, 0)
            stop = starts[k + 1] if k + 1 < len(starts) else len(wanted)
            if start >= 0:
                origin = tuple(wanted[start - 1].tolist()) if start else pose.offset
            span = slice(first, stop)
            w = clocks.weight[span]
            on = ~np.isnan(w)
            a = np.array(origin)
            rows = wanted[span]
            rows[on] = a + (rows[on] - a) * w[on][:, None]
        return origin


def sample(animator: Animator, kind: str, intensity: float, seconds: float) -> list[Command]:
    """The commands the arm would get for one motion alone at a constant intensity:
    endurance for ``seconds``; or one avoidance from neutral, then idle for ``seconds``."""
    if kind == "endurance":
        frames = [
            Frame(i, None, 0.0, 0.0, 0.0, Phase.endurance, "", intensity, "")
            for i in range(frames_for(seconds))
        ]
    else:
        length = animator.avoidance.frames(intensity)
        frames = [
            Frame(i, None, 0.0, 0.0, 0.0, Phase.avoidance, "", intensity, "avoid" if i == 0 else "")
            for i in range(length)
        ] + [
            Frame(length + i, None, 0.0, 0.0, 0.0, Phase.idle, "", 0.0, "")
            for i in range(frames_for(seconds))
        ]
    _, commands = animator.play(animator.start(), Frames.of(frames))
    return [commands.command(i) for i in range(len(commands))]


def hold_neutral(animator: Animator, pose: Pose) -> tuple[Pose, Command]:
    """Head for neutral within the envelope, whatever the model says (the sensor is lost),
    and leave the pose saying so, so that the motion resumes from where the arm really is."""
    previous = pose.sent if pose.sent is not None else animator.neutral
    command = animator.envelope.enforce(animator.neutral, previous, animator.neutral_speed, False)
    offset = tuple(t - n for t, n in zip(command.target, animator.neutral, strict=True))
    return Pose(offset=offset, sent=command.target, source=Phase.idle), command
