"""The motion generator's clocks, all frames of a block at once (avoidctl.step.clocks),
against the frame-by-frame loop they replace, kept here as the reference: every column
equal to the bit, the same fades, the same state after, for the shipped motions of each
Dominance, the masked one, and the edge cases the loop has (a block that starts inside a
fade or a one-shot, at rest or not, with a fire where nothing plays)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_replay_speed_paths import session_log

from avoidctl.records.distance_log import read_distance_log
from avoidctl.step.animate import BLEND_S, Animator, Pose
from avoidctl.step.clocks import Clocks, Held
from avoidctl.step.curve import ZERO, frames_for, min_jerk
from avoidctl.step.model import AVOIDANCE, ENDURANCE, IDLE, MASKED, PHASES, Frame, Frames, Phase
from avoidctl.step.rate import FRAME_S
from conftest import pipeline

EXPRESSIVE = ["expression.enabled=true"]  # a masked one-shot to play as well
SETTINGS = [
    (r, d, o)
    for r in ("friend", "stranger")
    for d in ("low", "medium", "high")
    for o in ([], EXPRESSIVE)
]


def loop_clocks(animator: Animator, pose: Pose, frames: Frames) -> Clocks:
    """The clocks frame by frame, as the motion generator computed them before."""
    count = len(frames)
    stepped: list[int] = []
    amplitude_of: list[float] = []
    tau_of: list[float] = []
    avoid_t_of: list[float] = []
    avoid_speed_of: list[float] = []
    weight_of: list[float] = []
    fades: list[int] = []
    tau, amplitude = pose.tau, pose.amplitude
    avoid_t, scale, avoid_speed = pose.avoid_t, pose.avoid_scale, pose.avoid_speed
    source, blend_left = PHASES.index(pose.source), pose.blend_left
    at_rest = source == IDLE and not blend_left and pose.offset == ZERO
    fade_frames = frames_for(BLEND_S)
    lo, hi = animator.endurance.tempo_range
    phases, fired, levels = frames.phase.tolist(), frames.fired.tolist(), frames.intensity.tolist()
    for i in range(count):
        phase = phases[i]
        if phase == IDLE == source and not blend_left and tau == 0.0 and amplitude == 0.0:
            at_rest = True
            continue
        if phase < AVOIDANCE:
            amplitude = levels[i] if phase == ENDURANCE else 0.0
        if phase == IDLE == source:
            tau = 0.0
        else:
            tau += FRAME_S * (lo + (hi - lo) * min(amplitude, 1.0))
        if fired[i]:
            action = animator.action(phase)
            scale = action.time_scale(levels[i])
            avoid_t, avoid_speed = FRAME_S * scale, action.speed(levels[i])
        elif phase >= AVOIDANCE:
            avoid_t += FRAME_S * scale
        if (fired[i] or phase != source) and not (phase == ENDURANCE and at_rest):
            fades.append(i)
            blend_left = fade_frames
        if blend_left > 0:
            weight_of.append(min_jerk(1.0 - (blend_left - 1) / fade_frames))
            blend_left -= 1
        else:
            weight_of.append(math.nan)
        at_rest = phase == IDLE and not blend_left
        stepped.append(i)
        amplitude_of.append(amplitude)
        tau_of.append(tau)
        avoid_t_of.append(avoid_t)
        avoid_speed_of.append(avoid_speed)
        source = phase

    def spread(values: list[float], rest: float) -> np.ndarray:
        column = np.full(count, rest)
        column[stepped] = values
        return column

    return Clocks(
        spread(amplitude_of, 0.0),
        spread(tau_of, 0.0),
        spread(avoid_t_of, 0.0),
        spread(avoid_speed_of, 0.0),
        spread(weight_of, math.nan),
        fades,
        Held(source, tau, amplitude, avoid_t, scale, avoid_speed, blend_left),
    )


def assert_same_clocks(animator: Animator, pose: Pose, frames: Frames) -> None:
    want, got = loop_clocks(animator, pose, frames), animator.clocks(pose, frames)
    for name in ("amplitude", "tau", "avoid_t", "avoid_speed", "weight"):
        a, b = getattr(want, name), getattr(got, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert got.fades == want.fades
    for name in Held.__slots__:
        a, b = getattr(want.held, name), getattr(got.held, name)
        assert type(a) is type(b) and repr(a) == repr(b), name  # repr: -0.0 is not 0.0


def frames_of(codes: list[int], fires: list[bool], levels: list[float]) -> Frames:
    return Frames.of(
        [
            Frame(
                i,
                None,
                0.0,
                0.0,
                0.0,
                PHASES[code],
                "",
                level,
                ("masked" if code == MASKED else "avoid") if fire else "",
            )
            for i, (code, fire, level) in enumerate(zip(codes, fires, levels, strict=True))
        ]
    )


@pytest.mark.parametrize(("relationship", "dominance", "overrides"), SETTINGS)
def test_the_clocks_of_a_session_are_the_loops_block_after_block(
    relationship: str, dominance: str, overrides: list[str], tmp_path: Path
) -> None:
    """A session's frames (its avoidances, masked ones before an audience, rests and
    blanks) in blocks of odd sizes, each from the pose the one before left: each block's
    clocks as the loop's."""
    pipe = pipeline(relationship, dominance, overrides)
    log = read_distance_log(session_log(tmp_path / "log.csv", 4000, seed=3, times=True))
    state = pipe.start()
    seen = np.zeros(len(PHASES), dtype=int)
    # tiny blocks over the session's first 420 frames (a block of one is a frame at a
    # time, which the live loop already is), the larger over the whole of it
    for size, blocks in ((1, 420), (7, 60), (333, None), (1000, None), (2659, None)):
        for block in itertools.islice(log.blocks(size), blocks):
            audience = np.full(len(block.readings), 2 if overrides else 0)
            pose = state.pose
            state, frames, _ = pipe.advance(state, block.readings, audience)
            assert_same_clocks(pipe.animator, pose, frames)
            seen += np.bincount(frames.phase, minlength=len(PHASES))
        state = pipe.start()
    assert seen[IDLE] and seen[ENDURANCE] and seen[AVOIDANCE] + seen[MASKED]
    assert bool(seen[MASKED]) == bool(overrides)


@st.composite
def any_frames(draw: st.DrawFn, masked: bool) -> Frames:
    """Any sequence of phases, fires and intensities, even ones the model never makes (a
    fire on an idle frame), in runs as a session has them."""
    codes: list[int] = []
    fires: list[bool] = []
    levels: list[float] = []
    for _ in range(draw(st.integers(1, 12))):
        code = draw(st.sampled_from([IDLE, ENDURANCE, AVOIDANCE, *([MASKED] if masked else [])]))
        length = draw(st.integers(1, 40))
        level = st.floats(0.0, 3.0) | st.sampled_from([0.0, 1.0, 0.25, 1e-300])
        codes += [code] * length
        fires += [
            draw(st.booleans()) if k == 0 or code >= AVOIDANCE else False for k in range(length)
        ]
        levels += [draw(level) for _ in range(length)]
    return frames_of(codes, fires, levels)


@given(
    st.sampled_from(SETTINGS),
    any_frames(masked=True),
    st.integers(0, 200),
    st.booleans(),
)
def test_any_frames_have_the_loops_clocks_from_any_pose(
    setting: tuple[str, str, list[str]], frames: Frames, cut: int, away: bool
) -> None:
    """From the start, and from the pose a first part of the frames leaves (inside a
    fade, a one-shot, a rest), as the live loop goes on frame after frame: the loop's
    clocks."""
    animator = pipeline(*setting).animator
    if animator.masked is None:
        frames = frames_of(
            [AVOIDANCE if c == MASKED else c for c in frames.phase.tolist()],
            frames.fired.tolist(),
            frames.intensity.tolist(),
        )
    pose = animator.start()
    if away:  # an arm held off neutral (the sensor lost): no endurance starts at once
        pose = Pose(offset=(1.0, 0, 0, 0, 0, 0), sent=pose.sent)
    assert_same_clocks(animator, pose, frames)
    cut = min(cut, len(frames) - 1)
    if cut:
        first = frames_of(
            frames.phase[:cut].tolist(),
            frames.fired[:cut].tolist(),
            frames.intensity[:cut].tolist(),
        )
        pose, _ = animator.play(pose, first)
        rest = frames_of(
            frames.phase[cut:].tolist(),
            frames.fired[cut:].tolist(),
            frames.intensity[cut:].tolist(),
        )
        assert_same_clocks(animator, pose, rest)


@pytest.mark.parametrize(
    ("codes", "fires"),
    [
        ([IDLE], [False]),
        ([IDLE], [True]),  # a fire where nothing plays: skipped at rest
        ([ENDURANCE], [False]),
        ([AVOIDANCE], [True]),
        ([AVOIDANCE] * 3, [False] * 3),  # a one-shot carried over, never fired here
        ([ENDURANCE, IDLE, IDLE, IDLE, IDLE, IDLE, IDLE, ENDURANCE], [False] * 8),
        ([ENDURANCE, IDLE, ENDURANCE, IDLE, IDLE, IDLE, IDLE, IDLE, ENDURANCE], [False] * 9),
        ([AVOIDANCE, AVOIDANCE, ENDURANCE, AVOIDANCE, IDLE], [True, True, False, False, True]),
    ],
)
@pytest.mark.parametrize(
    "pose",
    [
        Pose(),
        Pose(source=Phase.idle, tau=0.25, blend_left=0),  # the first idle after a motion
        Pose(source=Phase.idle, blend_left=3, offset=(2.0, 0, 0, 0, 0, 0)),
        Pose(source=Phase.avoidance, avoid_t=1.3, avoid_scale=0.7, avoid_speed=40),
        Pose(source=Phase.endurance, tau=12.5, amplitude=0.8),
    ],
)
def test_edge_cases_have_the_loops_clocks(codes: list[int], fires: list[bool], pose: Pose) -> None:
    animator = pipeline("friend", "high").animator
    assert_same_clocks(animator, pose, frames_of(codes, fires, [0.6] * len(codes)))
