"""The one pipeline every command runs: a profile and its motions, validated, made into
the step's plain parameters for one relationship and Dominance.

    reading -> model.advance (clamp, n, s, phase) -> Animator (target) -> Envelope -> Command

The step itself (``avoidctl.step``) knows nothing of YAML or pydantic: this module is
where the validated models become its numbers. Run steps it one frame at a time and
replay a whole log in blocks, through the same ``Step.advance``; it is pure, so a run's
log replays exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict

from avoidctl.config.closeness import relationship_at
from avoidctl.config.expression import expression_of, long_term_of, masking_at
from avoidctl.config.motion import (
    Kind,
    LoadedMotion,
    Motion,
    check_in_envelope,
    curve_of,
    load_motion,
    resolve_motion_path,
)
from avoidctl.config.overrides import apply_overrides
from avoidctl.config.profile import (
    LoadedProfile,
    Profile,
    Safety,
    load_profile,
    resolved,
)
from avoidctl.config.yamlfile import M, YamlDocument, parse_yaml, refuse_other_kind, validate
from avoidctl.errors import InputError, Problem
from avoidctl.step.animate import Animator, Avoidance, Endurance
from avoidctl.step.curve import Joints
from avoidctl.step.envelope import Commands, Envelope
from avoidctl.step.model import Audience, Frames, Params, Readings
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName
from avoidctl.step.rate import FPS
from avoidctl.step.stages import Step, StepState


@dataclass(frozen=True, slots=True)
class Setup:
    """A validated profile with its six motions, each checked against its envelope."""

    loaded: LoadedProfile
    motions: dict[str, LoadedMotion]

    def sources(self) -> dict[str, Any]:
        """The exact text of the profile and of every motion file, with their paths:
        ``setup_from_sources`` makes the same setup again from this alone."""
        return Sources(
            profile=_stored(self.loaded.path, self.loaded.doc.text),
            motions={name: _stored(m.path, m.doc.text) for name, m in sorted(self.motions.items())},
        ).model_dump()

    def as_record(self) -> dict[str, Any]:
        """What a run's sidecar keeps of it: the profile resolved (for people) and the
        sources (for replay)."""
        return {"profile": resolved(self.loaded), "source": self.sources()}


class StoredFile(BaseModel):
    """A file as it was read: where from, and its text."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)
    path: str
    text: str


class Sources(BaseModel):
    """A setup's files as read: the profile and the motions by name."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)
    profile: StoredFile
    motions: dict[str, StoredFile]


def _stored(path: Path, text: str) -> StoredFile:
    return StoredFile(path=str(path.absolute()), text=text)


def setup_from_sources(
    sources: Sources, overrides: list[str], where: str, *, read_files: bool = False
) -> Setup:
    """The setup the sources were taken from, through the very parsing and validation of
    ``load`` and ``with_overrides``, reading no file (unless ``read_files``: then a motion
    the overrides name that is not among the sources is looked up as ``load`` would).
    Problems name each file as stored in ``where``."""
    problems: list[Problem] = []
    loaded: LoadedProfile | None = None
    try:
        doc, profile = _parsed(sources.profile, "profile", Profile, where)
        loaded = LoadedProfile(profile, Path(sources.profile.path), doc)
    except InputError as exc:
        problems.extend(exc.problems)
    motions = {}
    for name, stored in sources.motions.items():
        try:
            doc, motion = _parsed(stored, "motion file", Motion, where)
            motions[name] = LoadedMotion(motion, Path(stored.path), doc)
        except InputError as exc:
            problems.extend(exc.problems)
    if problems or loaded is None:
        raise InputError(problems)
    return with_overrides(Setup(loaded, motions), overrides, read_files=read_files)


def _parsed(stored: StoredFile, kind: str, model: type[M], where: str) -> tuple[YamlDocument, M]:
    """A stored file parsed and validated as loading the file does."""
    doc = parse_yaml(stored.text, f"{stored.path} (as stored in {where})")
    refuse_other_kind(doc, kind)
    return doc, validate(model, doc)


def load(profile: str = "default", overrides: list[str] | None = None) -> Setup:
    """Load a profile and every motion it names; all problems at once, file:line each."""
    return with_overrides(Setup(load_profile(profile), {}), overrides or [])


def with_overrides(setup: Setup, overrides: list[str], *, read_files: bool = True) -> Setup:
    """The setup with ``KEY=VALUE`` overrides applied to its profile, validated, and its
    motions checked against the resulting envelope. Motion files are read once and kept
    (sweeps build thousands of setups from one); a motion the setup does not have is read
    from its file, or, without ``read_files``, is a problem. Overrides the setup already
    has stay, and the new ones go on top (a sweep's values over the run's ``--set``)."""
    loaded = setup.loaded
    if overrides:
        doc = loaded.doc
        every = (*loaded.overrides, *overrides)
        try:
            profile = validate(Profile, doc, apply_overrides(doc.data, list(every)))
        except InputError as exc:  # the file itself validated: the overrides are at fault
            given = "--set " + " ".join(every)
            raise InputError(
                [Problem(e.message, source=given, field=e.field) for e in exc.problems]
            ) from None
        loaded = LoadedProfile(profile, loaded.path, doc, every)
    p, doc = loaded.profile, loaded.doc
    motions = dict(setup.motions)
    problems = []
    gain = max(p.relationships.get(r).amplitude_gain for r in RelationshipName)
    for name, kind, where in _named_motions(p):
        try:
            if name not in motions and not read_files:
                problems.append(doc.problem(where, f"{name} is not among the stored motions"))
                continue
            if name not in motions:
                try:
                    resolve_motion_path(name)
                except InputError:
                    problems.append(doc.problem(where, f"no motion file {name}.yaml in motions/"))
                    continue
                motions[name] = load_motion(name)
            _checked_envelope(motions[name], p, gain)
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


def _named_motions(p: Profile) -> list[tuple[str, Kind, tuple[str, ...]]]:
    """Every motion the profile names, its kind and where: Table I's six, and, with
    ``expression`` on, each masked motion (once, where first named)."""
    named: list[tuple[str, Kind, tuple[str, ...]]] = [
        (getattr(p.motions.get(dom), kind.value), kind, ("motions", dom.value, kind.value))
        for dom in Dominance
        for kind in Kind
    ]
    if p.expression.enabled:
        masked = {}
        for rel in reversed(RelationshipName):
            where = ("expression", rel.value, "masked_motion")
            masked[p.expression.get(rel).masked_motion] = where
        named += [(name, Kind.avoidance, where) for name, where in masked.items()]
    return named


def _checked_envelope(motion: LoadedMotion, p: Profile, gain: float) -> None:
    """check_in_envelope, remembered on the motion for what the check depends on: the
    neutral pose, the limits, the step bound and ``gain``, the largest amplitude gain."""
    key = (p.robot.neutral_deg, p.safety.joint_limits_deg, p.safety.max_step_deg, gain)
    if key not in motion.checked:
        check_in_envelope(motion, p)
        motion.checked.add(key)


def params_of(
    p: Profile,
    relationship: RelationshipName | RelationshipChoice,
    dominance: Dominance,
    avoidance_frames: Callable[[float], int],
    calibration: tuple[float, float] = (1.0, 0.0),
    masked_frames: Callable[[float], int] | None = None,
) -> Params:
    """The model's parameters for one relationship (a name, or a closeness: see
    ``closeness.relationship_at``) and Dominance; ``calibration`` is the sensor's
    (scale, offset_cm); ``masked_frames`` the masked motion's length (with
    ``expression`` on)."""
    rel = relationship_at(p, relationship)
    choice = RelationshipChoice.of(relationship)
    a, b = rel.curve()
    motions = p.motions.get(dominance)
    return Params(
        a=a,
        b=b,
        decay=p.decay if rel.decay is None else rel.decay,
        personal_space_cm=rel.personal_space_cm,
        tolerance=rel.tolerance,
        max_dislike=rel.max_dislike,
        idle_floor=p.idle_floor * rel.tolerance,
        min_cm=p.clamp.min_cm,
        below_min_cm=p.clamp.below_min_cm,
        max_cm=p.clamp.max_cm,
        above_max_cm=p.clamp.above_max_cm,
        hold_frames=round(p.missing_reading.hold_s * FPS),
        missing_cm=p.missing_reading.then_cm,
        median_window=p.median_window,
        avoidance_frames=avoidance_frames,
        endurance_motion=motions.endurance,
        avoidance_motion=motions.avoidance,
        scale=calibration[0],
        offset_cm=calibration[1],
        approach_gain=rel.approach_gain,
        approach_ref_cm_s=rel.approach_ref_cm_s,
        approach_max_cm_s=p.approach_max_cm_s,
        discharge=1.0 if p.after_avoidance.factor is None else p.after_avoidance.factor,
        long_term=long_term_of(p.long_term),
        expression=None
        if masked_frames is None
        else expression_of(p.expression, p.relationships, choice, masked_frames),
    )


def envelope_of(safety: Safety) -> Envelope:
    return Envelope(
        limits=tuple(safety.joint_limits_deg),
        max_speed=safety.max_speed_pct,
        approach_max_speed=min(safety.strike_max_speed_pct, safety.max_speed_pct),
        max_step=safety.max_step_deg,
    )


def endurance_of(motion: Motion, neutral: Joints, amplitude_gain: float) -> Endurance:
    assert motion.speed_pct is not None and motion.scales is not None
    tempo = motion.tempo_range if motion.scales in ("tempo", "both") else (1.0, 1.0)
    return Endurance(
        curve_of(motion, neutral),
        motion.scales in ("amplitude", "both"),
        tempo,
        motion.speed_pct,
        amplitude_gain,
        motion.approaches_person,
    )


def avoidance_of(
    motion: Motion,
    neutral: Joints,
    envelope: Envelope,
    amplitude_gain: float,
    speed_gain: float,
) -> Avoidance:
    assert motion.speed is not None and motion.returns is not None
    return Avoidance(
        curve_of(motion, neutral),
        motion.speed.min,
        motion.speed.max,
        speed_gain,
        envelope.speed_cap(motion.approaches_person),
        motion.approaches_person,
        motion.returns.to == "endurance",
        motion.returns.duration_s,
        amplitude_gain,
    )


def make_animator(
    p: Profile,
    relationship: RelationshipName | RelationshipChoice,
    endurance: Motion,
    avoidance: Motion,
    masked: Motion | None = None,
) -> Animator:
    """The motion generator for two motions under a profile's pose, gains and envelope.
    The relationship's ``amplitude_gain`` scales both motions' offsets from neutral (the
    paper: "motion gains" per relationship; the load-time envelope check applies the
    largest one to every motion), its ``speed_gain`` the avoidance's speed only (and
    the masked one's, shown for an avoidance held back)."""
    gains = relationship_at(p, relationship)
    neutral = p.robot.neutral_deg
    envelope = envelope_of(p.safety)
    return Animator(
        neutral,
        envelope,
        endurance_of(endurance, neutral, gains.amplitude_gain),
        avoidance_of(avoidance, neutral, envelope, gains.amplitude_gain, gains.speed_gain),
        p.robot.neutral_speed_pct,
        None
        if masked is None
        else avoidance_of(masked, neutral, envelope, gains.amplitude_gain, gains.speed_gain),
    )


def animator_for(
    setup: Setup,
    motion: Motion,
    relationship: RelationshipName | RelationshipChoice | None = None,
) -> Animator:
    """An animator playing ``motion`` (any file, not only the profile's), for previews: the
    other slot takes the profile's own motion of the other kind."""
    p = setup.loaded.profile
    pair = p.motions.get(p.dominance)
    endurance = motion if motion.kind is Kind.endurance else setup.motions[pair.endurance].motion
    avoidance = motion if motion.kind is Kind.avoidance else setup.motions[pair.avoidance].motion
    return make_animator(p, relationship or p.relationship, endurance, avoidance)


@dataclass(frozen=True, slots=True)
class Pipeline:
    """A setup resolved for one relationship (by name or closeness), Dominance and sensor
    calibration: the step it runs, and where that step came from."""

    setup: Setup
    relationship: RelationshipChoice
    dominance: Dominance
    step: Step

    @classmethod
    def build(
        cls,
        setup: Setup,
        relationship: RelationshipName | RelationshipChoice | None = None,
        dominance: Dominance | None = None,
        calibration: tuple[float, float] = (1.0, 0.0),
    ) -> Pipeline:
        """``calibration``: the sensor's (scale, offset_cm), applied to raw readings."""
        p = setup.loaded.profile
        rel = RelationshipChoice.of(relationship or p.relationship)
        dom = dominance or p.dominance
        pair = p.motions.get(dom)
        masked = None
        if p.expression.enabled:
            masked = setup.motions[
                masking_at(p.expression, p.relationships, rel).masked_motion
            ].motion
        motions = setup.motions
        endurance, avoidance = motions[pair.endurance].motion, motions[pair.avoidance].motion
        animator = make_animator(p, rel, endurance, avoidance, masked)
        masked_frames = None if animator.masked is None else animator.masked.frames
        params = params_of(p, rel, dom, animator.avoidance.frames, calibration, masked_frames)
        return cls(setup, rel, dom, Step(params, animator))

    @property
    def params(self) -> Params:
        return self.step.params

    @property
    def animator(self) -> Animator:
        return self.step.animator

    def start(self, strain: float = 0.0) -> StepState:
        return self.step.start(strain)

    def advance(
        self, state: StepState, readings: Readings, audience: Audience = None
    ) -> tuple[StepState, Frames, Commands]:
        """A frame per reading (and per audience count; None: nobody watching)."""
        return self.step.advance(state, readings, audience)
