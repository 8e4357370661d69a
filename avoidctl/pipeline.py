"""The one pipeline every command runs: a profile and its motions, resolved for one
relationship and Dominance, stepped one frame at a time.

    reading -> model.advance (clamp, n, s, phase) -> Animator (target) -> Envelope -> Command

Run steps it one frame at a time and replay a whole log at once, through the same
``Pipeline.advance``; it is pure, so a run's log replays exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from avoidctl.animate import Animator, Avoidance, Endurance, Pose
from avoidctl.envelope import Commands, Envelope
from avoidctl.errors import InputError, Problem
from avoidctl.model import Frames, Params, State, advance
from avoidctl.motion import (
    Kind,
    LoadedMotion,
    Motion,
    check_in_envelope,
    load_motion,
    resolve_motion_path,
)
from avoidctl.names import Dominance, RelationshipName
from avoidctl.profile import LoadedProfile, Profile, apply_overrides, load_profile
from avoidctl.yamlfile import validate


@dataclass(frozen=True, slots=True)
class Setup:
    """A validated profile with its six motions, each checked against its envelope."""

    loaded: LoadedProfile
    motions: dict[str, LoadedMotion]


def load(profile: str = "default", overrides: list[str] | None = None) -> Setup:
    """Load a profile and every motion it names; all problems at once, file:line each."""
    return with_overrides(Setup(load_profile(profile), {}), overrides or [])


def with_overrides(setup: Setup, overrides: list[str]) -> Setup:
    """The setup with ``KEY=VALUE`` overrides applied to its profile, validated, and its
    motions checked against the resulting envelope. Motion files are read once and kept
    (sweeps build thousands of setups from one)."""
    loaded = setup.loaded
    if overrides:
        doc = loaded.doc
        try:
            profile = validate(Profile, doc, apply_overrides(doc.data, overrides))
        except InputError as exc:  # the file itself validated: the overrides are at fault
            given = "--set " + " ".join(overrides)
            raise InputError(
                [Problem(e.message, source=given, field=e.field) for e in exc.problems]
            ) from None
        loaded = LoadedProfile(profile, loaded.path, doc)
    p, doc = loaded.profile, loaded.doc
    motions = dict(setup.motions)
    problems = []
    for dominance in Dominance:
        pair = p.motions.get(dominance)
        for kind in Kind:
            name = getattr(pair, kind.value)
            where = ("motions", dominance.value, kind.value)
            try:
                if name not in motions:
                    try:
                        resolve_motion_path(name)
                    except InputError:
                        problems.append(
                            doc.problem(where, f"no motion file {name}.yaml in motions/")
                        )
                        continue
                    motions[name] = load_motion(name)
                _checked_envelope(motions[name], p)
            except InputError as exc:
                problems.extend(exc.problems)
                continue
            if motions[name].motion.kind is not kind:
                problems.append(
                    doc.problem(
                        where,
                        f"{name} is an {motions[name].motion.kind.value} motion, not {kind.value}",
                    )
                )
    if problems:
        raise InputError(problems)
    return Setup(loaded, motions)


def _checked_envelope(motion: LoadedMotion, p: Profile) -> None:
    """check_in_envelope, remembered on the motion for what the check depends on: the
    neutral pose, the limits, the step bound and the largest amplitude gain."""
    gain = max(p.relationships.get(r).amplitude_gain for r in RelationshipName)
    key = (p.robot.neutral_deg, p.safety.joint_limits_deg, p.safety.max_step_deg, gain)
    if key not in motion.checked:
        check_in_envelope(motion, p)
        motion.checked.add(key)


def make_animator(
    p: Profile, relationship: RelationshipName, endurance: Motion, avoidance: Motion
) -> Animator:
    """The motion generator for two motions under a profile's pose, gains and envelope."""
    gains = p.relationships.get(relationship)
    neutral = p.robot.neutral_deg
    envelope = Envelope.from_safety(p.safety)
    return Animator(
        neutral,
        envelope,
        Endurance.of(endurance, neutral, gains.amplitude_gain),
        Avoidance.of(avoidance, neutral, envelope, gains.amplitude_gain, gains.speed_gain),
        p.robot.neutral_speed_pct,
    )


def animator_for(
    setup: Setup, motion: Motion, relationship: RelationshipName | None = None
) -> Animator:
    """An animator playing ``motion`` (any file, not only the profile's), for previews: the
    other slot takes the profile's own motion of the other kind."""
    p = setup.loaded.profile
    pair = p.motions.get(p.dominance)
    endurance = motion if motion.kind is Kind.endurance else setup.motions[pair.endurance].motion
    avoidance = motion if motion.kind is Kind.avoidance else setup.motions[pair.avoidance].motion
    return make_animator(p, relationship or p.relationship, endurance, avoidance)


@dataclass(frozen=True, slots=True)
class StepState:
    dislike: State
    pose: Pose


@dataclass(frozen=True, slots=True)
class Pipeline:
    setup: Setup
    relationship: RelationshipName
    dominance: Dominance
    params: Params
    animator: Animator

    @classmethod
    def build(
        cls,
        setup: Setup,
        relationship: RelationshipName | None = None,
        dominance: Dominance | None = None,
        calibration: tuple[float, float] = (1.0, 0.0),
    ) -> Pipeline:
        """``calibration``: the sensor's (scale, offset_cm), applied to raw readings."""
        p = setup.loaded.profile
        rel = relationship or p.relationship
        dom = dominance or p.dominance
        pair = p.motions.get(dom)
        animator = make_animator(
            p, rel, setup.motions[pair.endurance].motion, setup.motions[pair.avoidance].motion
        )
        params = Params.from_profile(p, rel, dom, animator.avoidance.frames, calibration)
        return cls(setup, rel, dom, params, animator)

    def start(self) -> StepState:
        return StepState(State(), self.animator.start())

    def advance(
        self, state: StepState, readings: Sequence[float | None]
    ) -> tuple[StepState, Frames, Commands]:
        """A frame per reading: the model, then the motion generator and the envelope."""
        dislike, frames = advance(self.params, state.dislike, readings)
        pose, commands = self.animator.play(state.pose, frames)
        return StepState(dislike, pose), frames, commands
