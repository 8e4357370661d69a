"""What the arm must do, stated as properties of the step, and the paths no shipped file
exercises (a tempo-only motion, a return to neutral, median windows of 2, 4 and 5, an
idle floor of 0), each with a small fixture made here. Together with test_model and
test_motion these are the tests `bench/mutation.py` measures."""

from __future__ import annotations

import math
import statistics
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_motion import motions

from avoidctl.config.motion import Motion
from avoidctl.config.pipeline import avoidance_of, endurance_of, envelope_of, params_of
from avoidctl.config.profile import Safety
from avoidctl.step.animate import TEMPO_ONLY_FULL_AT, Animator, Pose, hold_neutral, sample
from avoidctl.step.curve import ZERO, frames_for, min_jerk
from avoidctl.step.envelope import Command, Commands, Envelope
from avoidctl.step.model import AVOIDANCE, ENDURANCE, IDLE, Frame, Frames, Phase, State, advance
from conftest import params, pipeline

NEUTRAL = (0.0, -10.0, -50.0, -30.0, 0.0, 0.0)
SAFETY = Safety.model_validate(
    {
        "joint_limits_deg": [
            [-160, 160],
            [-130, 130],
            [-140, 140],
            [-140, 140],
            [-145, 150],
            [-170, 170],
        ],
        "max_speed_pct": 80,
        "strike_max_speed_pct": 50,
        "max_step_deg": 8,
    }
)


def endurance_motion(scales: str = "amplitude") -> Motion:
    """A gentle loop: J1 to +4 and back in a second."""
    return Motion.model_validate(
        {
            "name": "sway",
            "kind": "endurance",
            "description": "a slow sway of the base",
            "interpolation": "linear",
            "loop": True,
            "scales": scales,
            "tempo_range": [1.0, 2.0] if scales != "amplitude" else [1.0, 1.0],
            "speed_pct": 30,
            "keyframes": [
                {"t": 0.0, "joints": [0, 0, 0, 0, 0, 0]},
                {"t": 0.5, "joints": [4, 0, 0, 0, 0, 0]},
                {"t": 1.0, "joints": [0, 0, 0, 0, 0, 0]},
            ],
        }
    )


def avoidance_motion(returns_to: str) -> Motion:
    """A slow reach: J2 to -10 over 2 s (5 deg a second, inside any step bound here)."""
    return Motion.model_validate(
        {
            "name": "lean",
            "kind": "avoidance",
            "description": "leans back from the hand",
            "interpolation": "linear",
            "speed": {"min": 50, "max": 50},
            "returns": {"to": returns_to, "duration_s": 1.0},
            "keyframes": [
                {"t": 0.0, "joints": [0, 0, 0, 0, 0, 0]},
                {"t": 2.0, "joints": [0, -10, 0, 0, 0, 0]},
            ],
        }
    )


def animator(endurance: Motion, avoidance: Motion) -> Animator:
    envelope = envelope_of(SAFETY)
    return Animator(
        NEUTRAL,
        envelope,
        endurance_of(endurance, NEUTRAL, 1.0),
        avoidance_of(avoidance, NEUTRAL, envelope, 1.0, 1.0),
        20,
    )


def frames(*runs: tuple[Phase, float, int]) -> Frames:
    """Frames from (phase, intensity, count) runs; an avoidance run fires on its first."""
    made: list[Frame] = []
    for phase, level, count in runs:
        for i in range(count):
            event = "avoid" if phase is Phase.avoidance and i == 0 else ""
            made.append(Frame(len(made) + 1, None, 0.0, 0.0, 0.0, phase, "", level, event))
    return Frames.of(made)


def offsets(commands: Commands) -> np.ndarray:
    return commands.targets - np.array(NEUTRAL)


# --- the envelope: toward the target, never past it, never more than a step ------------

joint = st.floats(-300, 300, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(joint, min_size=6, max_size=6),
    st.lists(st.lists(joint, min_size=6, max_size=6), min_size=1, max_size=30),
    st.floats(0.5, 20),
)
def test_every_command_moves_toward_its_target_and_never_past_it(
    start: list[float], wanted: list[list[float]], step: float
) -> None:
    limits = tuple((-150.0, 150.0) for _ in range(6))
    envelope = Envelope(limits, max_speed=80, approach_max_speed=50, max_step=step)
    sent = envelope.enforce_all(
        np.array(wanted), tuple(start), np.full(len(wanted), 20.0), np.zeros(len(wanted), bool)
    )
    previous = start
    for row, want in zip(sent.targets.tolist(), wanted, strict=True):
        for x, p, w in zip(row, previous, want, strict=True):
            goal = min(max(w, -150.0), 150.0)  # the target, inside the limits
            assert min(p, goal) - 1e-9 <= x <= max(p, goal) + 1e-9  # toward it, not past
            assert abs(x - p) <= step + 1e-9
            if abs(goal - p) <= step:
                assert abs(x - goal) <= 1e-9  # within a step: there
            else:
                assert abs(abs(x - p) - step) <= 1e-9  # else a whole step toward it
        previous = row


def test_a_target_within_reach_is_sent_as_it_is_and_one_beyond_a_step_at_a_time() -> None:
    envelope = Envelope(((-50.0, 50.0),) * 6, max_speed=80, approach_max_speed=50, max_step=5.0)
    command = envelope.enforce((20.0, -20.0, 3.0, 0, 0, 0), (0.0,) * 6, 30, False)
    assert command == Command((5.0, -5.0, 3.0, 0.0, 0.0, 0.0), 30)


@pytest.mark.parametrize("speed", [math.nan, math.inf, -math.inf])
def test_a_speed_that_is_not_a_number_is_the_slowest(speed: float) -> None:
    envelope = envelope_of(SAFETY)
    assert envelope.enforce(NEUTRAL, NEUTRAL, speed, False).speed == 1
    assert envelope.enforce(NEUTRAL, NEUTRAL, 0.2, False).speed == 1
    assert envelope.enforce(NEUTRAL, NEUTRAL, 300, False).speed == 80
    assert envelope.enforce(NEUTRAL, NEUTRAL, 300, True).speed == 50


def test_a_target_that_is_not_a_number_holds_the_joint() -> None:
    envelope = envelope_of(SAFETY)
    wanted = (math.nan, -10.0, math.inf, -30.0, -math.inf, 3.0)
    command = envelope.enforce(wanted, NEUTRAL, 20, False)
    assert command.target == (0.0, -10.0, -50.0, -30.0, 0.0, 3.0)


def test_commands_made_one_by_one_are_the_block_and_back() -> None:
    made = [Command(NEUTRAL, 20), Command((1.0, 2.0, 3.0, 4.0, 5.0, 6.0), 50)]
    block = Commands.of(made)
    assert len(block) == 2 and block.targets.shape == (2, 6)
    assert [block.command(i) for i in range(2)] == made
    empty = Commands.of([])
    assert len(empty) == 0 and empty.targets.shape == (0, 6)


# --- the model: medians, the idle floor, blocks and their frames -------------------------


@pytest.mark.parametrize("window", [2, 4, 5])
def test_a_median_window_is_the_median_of_the_last_readings(window: int) -> None:
    """Any window: the median of the last N readings as statistics.median gives it (the
    middle one, or the mean of the middle two), from the first frame on."""
    p = params("friend", overrides=[f"median_window={window}"])
    raw = [30.0, 80.0, 10.0, 55.0, 25.0, 90.0, 5.0, 42.0, 61.0, 18.0]
    state, block = advance(p, State(), raw)
    expected = [statistics.median(raw[max(0, i + 1 - window) : i + 1]) for i in range(len(raw))]
    assert block.distance_cm.tolist() == expected
    # and frame by frame it is the same
    one = State()
    for i, r in enumerate(raw):
        one, single = advance(p, one, [r])
        assert single.distance_cm[0] == expected[i]
    assert one == state


def test_the_idle_floor_is_a_strict_bound_and_zero_means_never_idle() -> None:
    p = params("friend")
    at_floor = replace(p, idle_floor=0.25, a=0.25, b=0.0)  # n = 0.25 at any near distance
    _, block = advance(at_floor, State(), [30.0])
    assert block.s[0] == 0.25 and block.phase[0] == IDLE  # s == floor: still idle
    _, block = advance(replace(at_floor, idle_floor=0.2499), State(), [30.0])
    assert block.phase[0] == ENDURANCE
    no_floor = params("friend", overrides=["idle_floor=0"])
    _, block = advance(no_floor, State(), [30.0] + [700.0] * 60)
    assert (block.s[1:] > 0).all() and (block.phase[1:] == ENDURANCE).all()


def test_an_empty_block_changes_nothing() -> None:
    p = params("friend")
    state, _ = advance(p, State(), [30.0, 30.0, None])
    after, block = advance(p, state, [])
    assert after == state and len(block) == 0 and block.first == state.frame + 1


def test_frames_made_one_by_one_keep_their_readings_and_events() -> None:
    p = params("friend")
    _, block = advance(p, State(), [30.0] * 8 + [None, 12.5])
    made = [block.frame(i) for i in range(len(block))]
    assert made[0].distance_raw_cm == 30.0 and made[8].distance_raw_cm is None
    assert made[9].distance_raw_cm == 12.5
    again = Frames.of(made)
    assert again.fired.tolist() == block.fired.tolist() and again.fired.any()
    assert [again.frame(i) for i in range(len(again))] == made


# --- motions: tempo-only, the way back, fades, rest, previews ---------------------------


def test_a_tempo_only_motion_fades_in_to_its_full_amplitude_at_a_quarter() -> None:
    endurance = endurance_of(endurance_motion("tempo"), NEUTRAL, 1.0)
    tau = np.array([0.5])  # the keyframe at +4 deg
    for level, share in ((0.0, 0.0), (0.1, 0.4), (TEMPO_ONLY_FULL_AT, 1.0), (0.9, 1.0)):
        row = endurance.offsets(tau, np.array([level]))[0]
        assert row[0] == pytest.approx(4.0 * share)
    assert endurance.tempo(0.0) == 1.0 and endurance.tempo(1.0) == 2.0


@pytest.mark.parametrize("returns_to", ["neutral", "endurance"])
def test_an_avoidance_returns_where_its_file_says(returns_to: str) -> None:
    """After its last keyframe an avoidance eases to neutral, or into the endurance it
    interrupted: at its last frame the arm is there, exactly."""
    anim = animator(endurance_motion(), avoidance_motion(returns_to))
    length = anim.avoidance.frames(1.0)
    pose, commands = anim.play(
        anim.start(), frames((Phase.endurance, 1.0, 33), (Phase.avoidance, 1.0, length))
    )
    last = offsets(commands)[-1]
    if returns_to == "neutral":
        assert last.tolist() == pytest.approx(list(ZERO))
    else:  # the sway under way, at the endurance's own clock and amplitude
        sway = anim.endurance.offsets(np.array([pose.tau]), np.array([pose.amplitude]))[0]
        assert sway[0] > 0.5 and last.tolist() == pytest.approx(sway.tolist())
    reached = offsets(commands)[33 : 33 + length, 1].min()
    assert reached == pytest.approx(-10.0, abs=0.5)  # the keyframe itself was reached


@settings(max_examples=200, deadline=None)
@given(motions("avoidance"), motions("endurance"), st.floats(0.0, 1.5))
def test_any_avoidance_ends_its_window_at_its_destination(
    avoidance: Motion, endurance: Motion, intensity: float
) -> None:
    """Whatever the motion and intensity, the clock at the last frame of the avoidance's
    window is past its return: the wanted offset there is neutral, or the endurance."""
    move = avoidance_of(avoidance, NEUTRAL, envelope_of(SAFETY), 1.0, 1.0)
    t_last = move.frames(intensity) * 0.1 * move.time_scale(intensity)
    assert t_last >= move.curve.end_s + move.return_s - 1e-9
    under = endurance_of(endurance, NEUTRAL, 1.0).offsets(np.array([0.37]), np.array([0.6]))
    got = move.offsets(np.array([t_last]), under)[0]
    goal = under[0] if move.return_to_endurance else np.zeros(6)
    assert got.tolist() == pytest.approx(goal.tolist(), abs=1e-9)


def test_a_change_of_motion_cross_fades_over_half_a_second() -> None:
    """From rest, an avoidance's first five frames (0.5 s) blend from neutral with the
    minimum-jerk weights 0.2 .. 1.0 of the way; from the fifth the motion is its own."""
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    _, commands = anim.play(anim.start(), frames((Phase.avoidance, 1.0, 12)))
    got = offsets(commands)[:, 1]
    scale = anim.avoidance.time_scale(1.0)
    clock = np.arange(1, 13) * 0.1 * scale  # advanced before it is read, as tau is
    own = anim.avoidance.curve.sample(clock)[:, 1]
    weights = [min_jerk(k / 5) for k in range(1, 6)] + [1.0] * 7
    assert got.tolist() == pytest.approx((own * np.array(weights)).tolist())


def test_the_amplitude_is_s_over_e_th_from_the_first_frame_and_zero_at_rest() -> None:
    """The paper: endurance "with intensity proportional to s/e_th". From rest the loop
    starts at neutral and plays at the frame's intensity at once, with no fade; at rest the
    amplitude and the loop clock are zero, so the next endurance starts from neutral."""
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    pose, commands = anim.play(anim.start(), frames((Phase.endurance, 0.6, 3)))
    assert pose.amplitude == 0.6
    tau = np.array([0.1, 0.2, 0.3])  # the clock advances before it is read
    own = anim.endurance.offsets(tau, np.full(3, 0.6))
    assert offsets(commands) == pytest.approx(own)
    assert offsets(commands)[0, 0] == pytest.approx(0.6 * 0.8)  # 0.1 s up the 4 deg ramp
    pose, _ = anim.play(pose, frames((Phase.endurance, 1.0, 20)))
    assert pose.amplitude == 1.0
    pose, _ = anim.play(pose, frames((Phase.idle, 0.0, 30)))
    assert pose.amplitude == 0.0 and pose.tau == 0.0 and pose.offset == ZERO
    pose, commands = anim.play(pose, frames((Phase.endurance, 0.3, 1)))
    assert pose.amplitude == 0.3  # s/e_th itself, not a step from zero
    assert offsets(commands)[0, 0] == pytest.approx(0.3 * 0.8)


def test_an_endurance_resumed_while_the_arm_is_still_on_its_way_back_fades_in() -> None:
    """Only an endurance that starts at rest skips the fade: one that starts while the arm
    is still easing back to neutral blends from where the arm is, and so does one right
    after the arm was held toward neutral from elsewhere (a lost sensor); after idle
    frames that want neutral the arm is at rest again."""
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    pose, _ = anim.play(anim.start(), frames((Phase.endurance, 1.0, 5)))  # at +4 deg
    pose, back = anim.play(pose, frames((Phase.idle, 0.0, 2)))
    assert pose.blend_left == 3
    pose, commands = anim.play(pose, frames((Phase.endurance, 1.0, 1)))
    first = offsets(commands)[0, 0]
    own = anim.endurance.offsets(np.array([pose.tau]), np.array([1.0]))[0, 0]
    arm = offsets(back)[-1, 0]
    w = min_jerk(1 / 5)
    assert first == pytest.approx(arm + (own - arm) * w) and first != pytest.approx(own)
    away = Pose(offset=(3.0, 0, 0, 0, 0, 0), sent=(3.0, -10.0, -50.0, -30.0, 0.0, 0.0))
    _, commands = anim.play(away, frames((Phase.endurance, 1.0, 1)))
    own = anim.endurance.offsets(np.array([0.1]), np.array([1.0]))[0, 0]
    assert offsets(commands)[0, 0] == pytest.approx(3.0 + (own - 3.0) * w)
    # held away, then idle back at neutral: at rest again, in one block as in several
    _, commands = anim.play(away, frames((Phase.idle, 0.0, 3), (Phase.endurance, 1.0, 1)))
    assert offsets(commands)[:, 0] == pytest.approx([0.0, 0.0, 0.0, own])


def test_nothing_to_play_changes_nothing() -> None:
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    pose = replace(anim.start(), tau=0.3, amplitude=0.5)
    after, commands = anim.play(pose, Frames.of([]))
    assert after == pose and len(commands) == 0 and commands.targets.shape == (0, 6)


def test_a_preview_of_an_avoidance_plays_it() -> None:
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    played = sample(anim, "avoidance", 1.0, 1.0)
    j2 = [c.target[1] - NEUTRAL[1] for c in played]
    assert min(j2) == pytest.approx(-10.0, abs=0.5) and j2[-1] == pytest.approx(0.0)
    assert len(played) == anim.avoidance.frames(1.0) + 10


def test_holding_neutral_leaves_the_pose_where_the_arm_is() -> None:
    """The sensor lost mid-motion: the arm heads for neutral a step at a time, and the
    pose says where it is, so the motion resumes from there without a jump."""
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    away = Pose(offset=(20.0, 0, 0, 0, 0, 0), sent=(20.0, -10.0, -50.0, -30.0, 0.0, 0.0))
    pose, command = hold_neutral(anim, away)
    assert command.target == (12.0, -10.0, -50.0, -30.0, 0.0, 0.0) and command.speed == 20
    assert pose.sent == command.target and pose.offset == (12.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert pose.source is Phase.idle
    _, commands = anim.play(pose, frames((Phase.endurance, 1.0, 3)))
    assert abs(commands.targets[0][0] - 12.0) <= SAFETY.max_step_deg


def test_the_default_profile_step_stays_in_its_envelope_for_any_log() -> None:
    """Every shipped Dominance over a hand that comes and goes: every command within the
    limits, within a step of the one before and at a capped speed."""
    for dominance in ("low", "medium", "high"):
        pipe = pipeline("friend", dominance)
        rng = np.random.default_rng(7)
        log = [float(x) if x > 3 else None for x in rng.uniform(0, 150, 600)]
        _, block, commands = pipe.advance(pipe.start(), log)
        envelope = pipe.animator.envelope
        previous = np.array(NEUTRAL)
        for row, speed, phase in zip(
            commands.targets, commands.speeds, block.phase.tolist(), strict=True
        ):
            assert (np.abs(row - previous) <= envelope.max_step + 1e-9).all()
            assert all(lo <= x <= hi for x, (lo, hi) in zip(row, envelope.limits, strict=True))
            approaching = phase == AVOIDANCE and pipe.animator.avoidance.approaches_person
            cap = envelope.approach_max_speed if approaching else envelope.max_speed
            assert 1 <= speed <= cap
            previous = row


def test_params_of_the_default_profile() -> None:
    """The profile's numbers reach the step as they are written (a spot check of the
    conversion the layout put in config.pipeline)."""
    pipe = pipeline("acquaintance", "low")
    p = params_of(
        pipe.setup.loaded.profile,
        pipe.relationship,
        pipe.dominance,
        pipe.animator.avoidance.frames,
    )
    assert p == pipe.params
    assert (p.tolerance, p.max_dislike, p.decay) == (2.0, 2.5, 0.7)
    assert (p.endurance_motion, p.avoidance_motion) == ("slumping", "escape")


# --- what the survivors of a mutation run pointed at -----------------------------------


def test_frames_for_counts_whole_frames() -> None:
    assert [frames_for(x) for x in (0.0, 0.05, 0.1, 0.5, 0.55, 1.0, 2.34)] == [
        1,
        1,
        1,
        5,
        6,
        10,
        24,
    ]


def test_an_endurance_loop_plays_its_keyframes() -> None:
    """At full intensity the sway reaches its +4 deg keyframe within one loop (1 s) and
    comes back: the loop clock runs at the tempo, the amplitude reaches 1."""
    anim = animator(endurance_motion(), avoidance_motion("neutral"))
    _, commands = anim.play(anim.start(), frames((Phase.endurance, 1.0, 40)))
    j1 = offsets(commands)[:, 0]
    assert j1[20:].max() == pytest.approx(4.0) and j1[20:].min() == pytest.approx(0.0)


def test_an_avoidance_ending_inside_a_block_ends_there() -> None:
    """Stepped as one block or as blocks of 1 and 60 (the live loop and replay), an
    avoidance that began in the first block ends where its window does."""
    p = params("friend")
    readings: list[float | None] = [10.0] * 3 + [400.0] * 80
    _, whole = advance(p, State(), readings)
    state, first = advance(p, State(), readings[:3])
    _, rest = advance(p, state, readings[3:])
    phases = [*first.phase.tolist(), *rest.phase.tolist()]
    assert phases == whole.phase.tolist()
    fired_at = int(np.flatnonzero(whole.fired)[0])
    ends = fired_at + p.avoidance_frames(float(whole.intensity[fired_at]))
    assert (whole.phase[fired_at:ends] == AVOIDANCE).all() and whole.phase[ends] != AVOIDANCE


def test_the_clamp_bounds_themselves_are_readings() -> None:
    p = params("friend")
    _, block = advance(p, State(), [p.min_cm, p.max_cm, p.min_cm - 0.01, p.max_cm + 0.01])
    assert block.distance_cm.tolist() == [p.min_cm, p.max_cm, p.below_min_cm, p.above_max_cm]


def test_an_avoidance_speed_never_falls_below_1_and_only_approaching_motions_are_capped() -> None:
    slow = avoidance_of(avoidance_motion("neutral"), NEUTRAL, envelope_of(SAFETY), 1.0, 0.001)
    assert slow.speed(0.0) == 1 and slow.speed(1.0) == 1
    toward = endurance_motion().model_copy(update={"approaches_person": True})
    anim = animator(toward, avoidance_motion("neutral"))  # the avoidance does not approach
    anim = replace(anim, avoidance=replace(anim.avoidance, speed_max=80, speed_min=80))
    _, commands = anim.play(
        anim.start(), frames((Phase.endurance, 1.0, 3), (Phase.avoidance, 1.0, 3))
    )
    assert commands.speeds.tolist() == [30, 30, 30, 80, 80, 80]  # not capped to 50 at all


def test_frames_made_one_by_one_keep_their_numbers_and_flags() -> None:
    p = params("friend")
    state, _ = advance(p, State(), [30.0] * 4)
    _, block = advance(p, state, [10.0] * 6)
    assert block.first == 5 and block.fired.dtype == np.bool_ and block.fired.any()
    again = Frames.of([block.frame(i) for i in range(len(block))])
    assert again.first == 5 and again.frame(0).frame == 5
    _, empty = advance(p, state, [])
    assert empty.n.size == empty.s.size == empty.distance_cm.size == 0


def test_going_to_neutral_is_never_capped_as_an_approach() -> None:
    """The way to neutral goes at the neutral speed even when it is above the strike cap:
    it never heads for the person."""
    anim = replace(animator(endurance_motion(), avoidance_motion("neutral")), neutral_speed=70)
    away = Pose(offset=(20.0, 0, 0, 0, 0, 0), sent=(20.0, -10.0, -50.0, -30.0, 0.0, 0.0))
    _, command = hold_neutral(anim, away)
    assert command.speed == 70
