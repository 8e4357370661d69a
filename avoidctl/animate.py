"""Motion generation: from each frame's phase and intensity to a joint target, continuously.

Endurance: target = neutral + amplitude * offset(tau), the loop's clock tau running at a
tempo set by the intensity; the amplitude follows s/e_th at a bounded rate so a jump in s
is not a jump of the arm. Avoidance: its keyframes play once, time-scaled by its speed
(set by s/e_max), then it returns to neutral or into the endurance it interrupted.
Whenever the source of the target changes, the output cross-fades from where the arm was
to the new trajectory, so nothing jumps; the envelope then bounds every step anyway.
"""

from __future__ import annotations

from dataclasses import dataclass

from avoidctl.envelope import Command, Envelope
from avoidctl.model import Frame, Phase
from avoidctl.motion import ZERO, Curve, Motion, frames_for
from avoidctl.profile import Joints
from avoidctl.rate import FRAME_S

BLEND_S = 0.5
AMPLITUDE_SLEW_PER_FRAME = 0.1
TEMPO_ONLY_FULL_AT = 0.25  # a tempo-only motion fades in up to a quarter of e_th


@dataclass(frozen=True, slots=True)
class Endurance:
    curve: Curve
    scales_amplitude: bool
    tempo_range: tuple[float, float]
    speed_pct: int
    amplitude_gain: float

    @classmethod
    def of(cls, motion: Motion, neutral: Joints, amplitude_gain: float) -> Endurance:
        assert motion.speed_pct is not None and motion.scales is not None
        tempo = motion.tempo_range if motion.scales in ("tempo", "both") else (1.0, 1.0)
        return cls(
            Curve(motion, neutral),
            motion.scales in ("amplitude", "both"),
            tempo,
            motion.speed_pct,
            amplitude_gain,
        )

    def tempo(self, amplitude: float) -> float:
        lo, hi = self.tempo_range
        return lo + (hi - lo) * min(amplitude, 1.0)

    def offset(self, tau: float, amplitude: float) -> tuple[float, ...]:
        """Intensity times the looped offset (times the relationship's gain). A motion whose
        intensity scales only its tempo still fades in from neutral, reaching its full
        amplitude at a quarter of e_th, so intensity 0 is always the neutral pose."""
        level = min(amplitude, 1.0)
        if not self.scales_amplitude:
            level = min(level / TEMPO_ONLY_FULL_AT, 1.0)
        scale = self.amplitude_gain * level
        return tuple(scale * x for x in self.curve.looped(tau))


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

    @classmethod
    def of(
        cls,
        motion: Motion,
        neutral: Joints,
        envelope: Envelope,
        amplitude_gain: float,
        speed_gain: float,
    ) -> Avoidance:
        assert motion.speed is not None and motion.returns is not None
        return cls(
            Curve(motion, neutral),
            motion.speed.min,
            motion.speed.max,
            speed_gain,
            envelope.speed_cap(motion.approaches_person),
            motion.approaches_person,
            motion.returns.to == "endurance",
            motion.returns.duration_s,
            amplitude_gain,
        )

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

    def offset(self, t: float) -> tuple[float, ...]:
        g = self.amplitude_gain
        return tuple(g * x for x in self.curve.at(t))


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


def _smooth(u: float) -> float:
    return u * u * u * (10 + u * (-15 + 6 * u))


@dataclass(frozen=True, slots=True)
class Animator:
    neutral: Joints
    envelope: Envelope
    endurance: Endurance
    avoidance: Avoidance
    neutral_speed: int

    def start(self) -> Pose:
        return Pose(sent=self.neutral)

    def animate(self, pose: Pose, frame: Frame) -> tuple[Pose, Command]:
        phase = frame.phase
        if (
            phase is Phase.idle
            and pose.source is Phase.idle
            and pose.blend_left == 0
            and pose.tau == 0.0
            and pose.amplitude == 0.0
            and pose.offset == ZERO
            and pose.sent == self.neutral
        ):  # resting at neutral: the full computation below would give this very pose
            neutral = self.neutral
            return pose, self.envelope.enforce(neutral, neutral, self.neutral_speed, False)
        tau, amplitude = pose.tau, pose.amplitude
        avoid_t, scale, avoid_speed = pose.avoid_t, pose.avoid_scale, pose.avoid_speed
        # the endurance clock and amplitude
        if phase is Phase.endurance:
            goal = frame.intensity
        elif phase is Phase.idle:
            goal = 0.0
        else:
            goal = amplitude  # held while an avoidance plays
        step = AMPLITUDE_SLEW_PER_FRAME
        amplitude = min(max(goal, amplitude - step), amplitude + step)
        if phase is Phase.idle and pose.source is Phase.idle:
            tau = 0.0
        else:
            tau += FRAME_S * self.endurance.tempo(amplitude)
        # the avoidance clock
        fired = frame.event == "avoid"
        if fired:
            avoid_t, scale = 0.0, self.avoidance.time_scale(frame.intensity)
            avoid_speed = self.avoidance.speed(frame.intensity)
        elif phase is Phase.avoidance:
            avoid_t += FRAME_S * scale
        # the wanted offset for this frame
        endurance = self.endurance.offset(tau, amplitude)
        if phase is Phase.avoidance:
            wanted = self._avoid_offset(avoid_t, endurance)
            speed, approaches = avoid_speed, self.avoidance.approaches_person
        elif phase is Phase.endurance:
            wanted, speed, approaches = endurance, self.endurance.speed_pct, False
        else:
            wanted, speed, approaches = ZERO, self.neutral_speed, False
        # cross-fade from where the arm was whenever the source changes
        blend_from, blend_left = pose.blend_from, pose.blend_left
        if fired or phase is not pose.source:
            blend_from, blend_left = pose.offset, frames_for(BLEND_S)
        if blend_left > 0:
            w = _smooth(1.0 - (blend_left - 1) / frames_for(BLEND_S))
            wanted = tuple(a + (b - a) * w for a, b in zip(blend_from, wanted, strict=True))
            blend_left -= 1
        target = tuple(n + x for n, x in zip(self.neutral, wanted, strict=True))
        previous = pose.sent if pose.sent is not None else self.neutral
        command = self.envelope.enforce(target, previous, speed, approaches)
        next_pose = Pose(
            wanted,
            command.target,
            phase,
            tau,
            amplitude,
            avoid_t,
            scale,
            avoid_speed,
            blend_from,
            blend_left,
        )
        return next_pose, command

    def _avoid_offset(self, t: float, endurance: tuple[float, ...]) -> tuple[float, ...]:
        av = self.avoidance
        if t <= av.curve.end_s:
            return av.offset(t)
        u = min((t - av.curve.end_s) / av.return_s, 1.0)
        w = _smooth(u)
        last = av.offset(av.curve.end_s)
        dest = endurance if av.return_to_endurance else ZERO
        return tuple(a + (b - a) * w for a, b in zip(last, dest, strict=True))


def sample(animator: Animator, kind: str, intensity: float, seconds: float) -> list[Command]:
    """The commands the arm would get for one motion alone at a constant intensity:
    endurance for ``seconds``; or one avoidance from neutral, then idle for ``seconds``."""
    pose = animator.start()
    commands = []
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
    for frame in frames:
        pose, command = animator.animate(pose, frame)
        commands.append(command)
    return commands


def hold_neutral(animator: Animator, pose: Pose) -> tuple[Pose, Command]:
    """Head for neutral within the envelope, whatever the model says (the sensor is lost),
    and leave the pose saying so, so that the motion resumes from where the arm really is."""
    previous = pose.sent if pose.sent is not None else animator.neutral
    command = animator.envelope.enforce(animator.neutral, previous, animator.neutral_speed, False)
    offset = tuple(t - n for t, n in zip(command.target, animator.neutral, strict=True))
    return Pose(offset=offset, sent=command.target, source=Phase.idle), command
