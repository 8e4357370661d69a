"""Motions: their files, generation, continuity and the safety envelope."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avoidctl.config.motion import Motion, load_motion
from avoidctl.config.pipeline import Pipeline, avoidance_of, endurance_of, envelope_of
from avoidctl.config.profile import HARDWARE_LIMITS_DEG, Safety
from avoidctl.step.animate import BLEND_S, Animator, Pose, sample
from avoidctl.step.curve import ZERO, frames_for
from avoidctl.step.envelope import Command, Envelope
from avoidctl.step.model import Frame, Frames, Phase
from conftest import DEFAULT_PROFILE, EXAMPLES, REPO, pipeline, run_cli, step_one

MOTIONS = ["slumping", "deep_breathing", "jitter", "escape", "push_away", "strike"]
DOMINANCE_OF = {
    "slumping": "low",
    "escape": "low",
    "deep_breathing": "medium",
    "push_away": "medium",
    "jitter": "high",
    "strike": "high",
}


def drive(
    pipe: Pipeline, readings: list[float | None]
) -> list[tuple[Frame, tuple[float, ...], int, tuple[float, ...]]]:
    """Frames with the target sent, its speed, and the target wanted before the envelope."""
    state = pipe.start()
    out = []
    for raw in readings:
        state, frame, command = step_one(pipe, state, raw)
        wanted = tuple(n + x for n, x in zip(pipe.animator.neutral, state.pose.offset, strict=True))
        out.append((frame, command.target, command.speed, wanted))
    return out


def assert_in_envelope(
    envelope: Envelope, start: tuple[float, ...], targets: list[tuple[float, ...]]
) -> None:
    previous = start
    for target in targets:
        for j, (x, (lo, hi)) in enumerate(zip(target, envelope.limits, strict=True)):
            assert lo <= x <= hi, f"J{j + 1} = {x} outside [{lo}, {hi}]"
            assert abs(x - previous[j]) <= envelope.max_step + 1e-9, (
                f"J{j + 1} stepped {x - previous[j]}"
            )
        previous = target


# --- any motion, any envelope, any frames: nothing leaves the envelope --------------------

angles = st.floats(min_value=-400, max_value=400, allow_nan=False)


@st.composite
def motions(draw: st.DrawFn, kind: str) -> Motion:
    n = draw(st.integers(min_value=2, max_value=6))
    gaps = draw(st.lists(st.floats(min_value=0.05, max_value=3), min_size=n - 1, max_size=n - 1))
    times = [0.0]
    for gap in gaps:
        times.append(times[-1] + gap)
    frames = [{"t": t, "joints": draw(st.lists(angles, min_size=6, max_size=6))} for t in times]
    base = {"name": "m", "kind": kind, "description": "d", "keyframes": frames}
    base["interpolation"] = draw(st.sampled_from(["linear", "smooth"]))
    if kind == "endurance":
        base.update(
            loop=True, scales=draw(st.sampled_from(["amplitude", "tempo", "both"])), speed_pct=50
        )
        base["tempo_range"] = (draw(st.floats(0.1, 4)), draw(st.floats(0.1, 4)))
    else:
        lo = draw(st.integers(1, 100))
        base.update(
            speed={"min": lo, "max": draw(st.integers(lo, 100))},
            returns={
                "to": draw(st.sampled_from(["neutral", "endurance"])),
                "duration_s": draw(st.floats(0.1, 3)),
            },
            approaches_person=draw(st.booleans()),
        )
    return Motion.model_validate(base)


@st.composite
def safeties(draw: st.DrawFn) -> Safety:
    limits = []
    for lo, hi in HARDWARE_LIMITS_DEG:
        a = draw(st.floats(min_value=lo, max_value=hi - 1))
        limits.append((a, draw(st.floats(min_value=a + 1, max_value=hi))))
    return Safety.model_validate(
        {
            "joint_limits_deg": limits,
            "max_speed_pct": draw(st.integers(1, 100)),
            "strike_max_speed_pct": draw(st.integers(1, 100)),
            "max_step_deg": draw(st.floats(min_value=0.1, max_value=15)),
        }
    )


frames_strategy = st.lists(
    st.tuples(
        st.sampled_from(list(Phase)),
        st.one_of(st.just(0.0), st.floats(min_value=0, max_value=5)),
        st.booleans(),
    ),
    max_size=120,
)


def play_in_blocks(
    animator: Animator, frames: list[Frame], sizes: list[int]
) -> tuple[Pose, list[Command]]:
    """Play the frames in blocks of the given sizes (the last block takes the rest)."""
    pose, commands, start = animator.start(), [], 0
    for size in [*sizes, len(frames)]:
        block = frames[start : start + size]
        if block:
            pose, played = animator.play(pose, Frames.of(block))
            commands.extend(played.command(i) for i in range(len(played)))
        start += size
    return pose, commands


@settings(max_examples=200, deadline=None)
@given(
    safeties(),
    st.lists(
        st.tuples(
            st.sampled_from([0.0, 0.5, 3.0, 20.0, 400.0]),
            st.lists(st.floats(-1, 1), min_size=6, max_size=6),
            st.booleans(),
        ),
        min_size=1,
        max_size=80,
    ),
)
def test_the_envelope_on_many_targets_is_the_envelope_on_each(
    safety: Safety, moves: list[tuple[float, list[float], bool]]
) -> None:
    """Targets that wander, jump and leave the limits: sent all at once, they come out
    as they do sent one at a time, each from the one before; all within the envelope."""
    envelope = envelope_of(safety)
    neutral = tuple((lo + hi) / 2 for lo, hi in safety.joint_limits_deg)
    wanted, at = [], list(neutral)
    for size, direction, approaches in moves:
        at = [x + size * u for x, u in zip(at, direction, strict=True)]
        wanted.append((tuple(at), approaches))
    one_by_one, previous = [], neutral
    for target, approaches in wanted:
        command = envelope.enforce(target, previous, 150.0, approaches)  # type: ignore[arg-type]
        one_by_one.append(command)
        previous = command.target
    together = envelope.enforce_all(
        np.array([t for t, _ in wanted]),
        neutral,  # type: ignore[arg-type]
        np.full(len(wanted), 150.0),
        np.array([a for _, a in wanted]),
    )
    assert [together.command(i) for i in range(len(together))] == one_by_one
    assert_in_envelope(envelope, neutral, [c.target for c in one_by_one])
    for command, (_, approaches) in zip(one_by_one, wanted, strict=True):
        assert command.speed == envelope.speed_cap(approaches)


@settings(max_examples=150, deadline=None)
@given(
    motions("endurance"),
    motions("avoidance"),
    motions("avoidance"),
    safeties(),
    frames_strategy,
    st.floats(0.1, 3),
    st.floats(0.1, 3),
    st.lists(st.integers(1, 40), max_size=6),
)
def test_no_target_ever_leaves_the_envelope(
    endurance: Motion,
    avoidance: Motion,
    masked: Motion,
    safety: Safety,
    frames: list,
    amp_gain: float,
    speed_gain: float,
    sizes: list[int],
) -> None:
    """Whatever the motions (the masked one shown for an avoidance held back among
    them), limits and frames, and however the frames are split into blocks (the live
    loop plays blocks of one, replay whole logs), every target is inside the envelope
    and the commands are the same."""
    envelope = envelope_of(safety)
    neutral = tuple((lo + hi) / 2 for lo, hi in safety.joint_limits_deg)
    animator = Animator(
        neutral,  # type: ignore[arg-type]
        envelope,
        endurance_of(endurance, neutral, amp_gain),  # type: ignore[arg-type]
        avoidance_of(avoidance, neutral, envelope, amp_gain, speed_gain),  # type: ignore[arg-type]
        20,
        avoidance_of(masked, neutral, envelope, amp_gain, speed_gain),  # type: ignore[arg-type]
    )
    made = [
        Frame(
            i,
            None,
            0.0,
            0.0,
            0.0,
            phase,
            "",
            intensity,
            {Phase.avoidance: "avoid", Phase.masked: "masked"}.get(phase, "") if fire else "",
        )
        for i, (phase, intensity, fire) in enumerate(frames, 1)
    ]
    pose, commands = play_in_blocks(animator, made, [len(made)])
    assert play_in_blocks(animator, made, [1] * len(made)) == (pose, commands)
    assert play_in_blocks(animator, made, sizes) == (pose, commands)
    targets = []
    for (phase, _intensity, _fire), command in zip(frames, commands, strict=True):
        targets.append(command.target)
        approaches = (phase is Phase.avoidance and avoidance.approaches_person) or (
            phase is Phase.masked and masked.approaches_person
        )
        cap = envelope.approach_max_speed if approaches else envelope.max_speed
        assert 1 <= command.speed <= cap
        assert all(math.isfinite(x) for x in command.target)
    assert_in_envelope(envelope, neutral, targets)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.one_of(st.none(), st.floats(min_value=-5, max_value=4000)), max_size=200),
    st.sampled_from(["stranger", "acquaintance", "friend", "partner"]),
    st.sampled_from(["low", "medium", "high"]),
)
def test_shipped_motions_stay_in_envelope_for_any_readings(
    readings: list, rel: str, dom: str
) -> None:
    pipe = pipeline(rel, dom)
    rows = drive(pipe, readings)
    assert_in_envelope(pipe.animator.envelope, pipe.animator.neutral, [r[1] for r in rows])


# --- the six shipped motions ----------------------------------------------------------


def scene(stay: float, frames_near: int = 80) -> list[float | None]:
    """Nobody, a hand held at ``stay`` cm, then nobody until the arm has settled."""
    return [700.0] * 5 + [stay] * frames_near + [700.0] * 120


@pytest.mark.parametrize("rel", ["friend", "acquaintance", "stranger"])
@pytest.mark.parametrize("dom", ["low", "medium", "high"])
def test_designed_continuity_without_the_envelope_clipping(rel: str, dom: str) -> None:
    """Endurance starting, intensity changing, avoidance taking over and the return to
    neutral are continuous by design: the envelope never has to cut a step short of an
    endurance or an avoidance under way. Only a cross-fade (the 0.5 s after the source of
    the target changes) out of low Dominance's slump, folded up to 30 deg at the intensity
    s/e_th had, into an escape or to neutral, may ask more than max_step_deg for a frame
    or two, and the envelope bounds them (test_shipped_motions_stay_in_envelope_...)."""
    pipe = pipeline(rel, dom)
    rows = drive(pipe, scene(10.0) + scene(30.0) + scene(60.0))
    phases = {r[0].phase for r in rows}
    assert {Phase.idle, Phase.endurance, Phase.avoidance} <= phases
    since_change, source = frames_for(BLEND_S), Phase.idle
    for frame, sent, _speed, wanted in rows:
        changed = frame.phase is not source or frame.event == "avoid"
        since_change = 0 if changed else since_change + 1
        source = frame.phase
        cut = max(abs(a - b) for a, b in zip(sent, wanted, strict=True))
        if dom == "low" and since_change < frames_for(BLEND_S):
            continue
        assert cut < 1e-9, frame


@pytest.mark.parametrize("dom", ["low", "medium", "high"])
def test_each_motion_starts_and_ends_at_neutral(dom: str) -> None:
    pipe = pipeline("friend", dom)
    neutral = pipe.animator.neutral
    rows = drive(pipe, scene(10.0))
    assert rows[0][1] == neutral
    # from rest the loop starts at neutral and is shown at once: its first frame is one
    # frame of the loop at that frame's s/e_th, within a step of neutral, as designed
    first_endurance = next(r for r in rows if r[0].phase is Phase.endurance)
    first_step = max(abs(a - b) for a, b in zip(first_endurance[1], neutral, strict=True))
    assert 0 < first_step <= pipe.animator.envelope.max_step
    assert first_endurance[1] == first_endurance[3]
    assert rows[-1][0].phase is Phase.idle and rows[-1][1] == pytest.approx(neutral, abs=1e-9)
    fired = next(i for i, r in enumerate(rows) if r[0].event == "avoid")
    # the avoidance takes over from where the arm was: the first step is small
    step = max(abs(a - b) for a, b in zip(rows[fired][1], rows[fired - 1][1], strict=True))
    assert step < pipe.animator.envelope.max_step


@pytest.mark.parametrize("name", MOTIONS)
def test_shipped_motion_files(name: str) -> None:
    motion = load_motion(name).motion
    assert motion.keyframes[0].joints == ZERO
    if motion.kind.value == "endurance":
        assert motion.loop and motion.keyframes[-1].joints == ZERO
        pipe = pipeline("friend", DOMINANCE_OF[name])
        assert pipe.params.endurance_motion == name
        assert pipe.animator.endurance.curve.points == [tuple(k.joints) for k in motion.keyframes]
        for tau in (0.0, 0.3, 1.7, 2.5, 9.9):
            rest = pipe.animator.endurance.offsets(np.array([tau]), np.array([0.0]))
            assert tuple(rest[0]) == ZERO
    assert len(motion.description) > 60


def test_endurance_at_intensity_zero_is_neutral() -> None:
    for dom in ("low", "medium", "high"):
        pipe = pipeline("friend", dom)
        commands = sample(pipe.animator, "endurance", 0.0, 10.0)
        assert all(c.target == pipe.animator.neutral for c in commands)


def test_endurance_amplitude_grows_with_intensity() -> None:
    pipe = pipeline("friend", "low")

    def reach(intensity: float) -> float:
        commands = sample(pipe.animator, "endurance", intensity, 10.0)
        return max(abs(c.target[2] - pipe.animator.neutral[2]) for c in commands)

    assert 0 < reach(0.3) < reach(0.6) < reach(1.0)


def test_avoidance_faster_and_shorter_with_intensity() -> None:
    av = pipeline("friend", "high").animator.avoidance
    assert av.speed(0.0) < av.speed(0.5) < av.speed(1.0) == 50
    assert av.frames(0.1) > av.frames(0.5) > av.frames(1.0)


def test_strike_never_exceeds_its_cap() -> None:
    for overrides, cap in ((["friend.speed_gain=3"], 50), (["safety.strike_max_speed_pct=20"], 20)):
        pipe = pipeline("friend", "high", overrides)
        rows = drive(pipe, scene(0.0, 200))
        strike = [speed for frame, _t, speed, _w in rows if frame.motion == "strike"]
        assert strike and max(strike) == cap
        jitter = [speed for frame, _t, speed, _w in rows if frame.motion == "jitter"]
        assert jitter and max(jitter) == 60


def test_relationship_gains_change_motion() -> None:
    friend = pipeline("friend", "low").animator
    stranger = pipeline("stranger", "low").animator
    tau, full = np.array([2.5]), np.array([1.0])
    assert stranger.endurance.offsets(tau, full)[0, 2] == pytest.approx(
        0.7 * friend.endurance.offsets(tau, full)[0, 2]
    )
    assert stranger.avoidance.speed(1.0) < friend.avoidance.speed(1.0)


@pytest.mark.parametrize("dom", ["low", "medium", "high"])
def test_amplitude_gain_scales_both_motions_and_speed_gain_only_the_avoidance(dom: str) -> None:
    """The paper adjusts "thresholds and motion gains" per relationship. amplitude_gain
    scales all that the relationship's motions ask of the arm, endurance and avoidance
    alike: frame for frame, the offsets from neutral at gain 0.5 are half those at 1, and
    the model's frames do not change. speed_gain changes only the avoidance's speed: the
    endurance before it is the same, target for target."""
    readings = scene(10.0, 40) + scene(30.0, 40)
    full = drive(pipeline("friend", dom), readings)
    half = drive(pipeline("friend", dom, ["friend.amplitude_gain=0.5"]), readings)
    assert [r[0] for r in half] == [r[0] for r in full]
    neutral = np.array(pipeline("friend", dom).animator.neutral)
    wanted_full = np.array([r[3] for r in full]) - neutral
    wanted_half = np.array([r[3] for r in half]) - neutral
    assert wanted_half == pytest.approx(0.5 * wanted_full, abs=1e-9)
    avoiding = [i for i, r in enumerate(full) if r[0].phase is Phase.avoidance]
    enduring = [i for i, r in enumerate(full) if r[0].phase is Phase.endurance]
    assert np.abs(wanted_full[avoiding]).max() > 15  # the avoidances are among them
    assert np.abs(wanted_full[enduring]).max() > 1

    slow = drive(pipeline("friend", dom, ["friend.speed_gain=0.5"]), readings)
    fired = next(i for i, r in enumerate(full) if r[0].event == "avoid")
    before = [r[0].phase for r in full[:fired]]
    assert before == [Phase.idle] * 5 + [Phase.endurance] * (fired - 5)
    assert [r[1:] for r in slow[:fired]] == [r[1:] for r in full[:fired]]
    assert slow[fired][0].event == "avoid" and slow[fired][2] < full[fired][2]


# --- files and commands --------------------------------------------------------------


def write_motion(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = (REPO / "motions" / f"{name}.yaml").read_text()
    assert old in text
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_out_of_range_keyframe_rejected_naming_keyframe_and_joint(tmp_path: Path) -> None:
    path = write_motion(
        tmp_path,
        "strike",
        "[0, -40, 30, 45, 0, 0]}      # stretches",
        "[0, -140, 30, 45, 0, 0]}      # stretches",
    )
    result = run_cli("motions", "validate", str(path))
    assert result.returncode == 2
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if "-140" in text)
    assert f"{path}:{line}: keyframes.2.joints.1: keyframe 3 (t=1.7 s) J2" in result.stderr
    assert "outside the limits [-130, 130]" in result.stderr


def test_too_fast_segment_rejected(tmp_path: Path) -> None:
    path = write_motion(tmp_path, "escape", "{t: 1.0, joints", "{t: 0.3, joints")
    result = run_cli("motions", "validate", str(path))
    assert (
        result.returncode == 2
        and "keyframe 1 to 2: J2 moves" in result.stderr
        and "max_step_deg 8" in result.stderr
    )


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ("kind: avoidance", "kind: avoid", ["kind", "'endurance' or 'avoidance'"]),
        ("{t: 1.0, joints", "{t: 0.0, joints", ["keyframes", "keyframe 2: t must be later"]),
        ("returns: {to: endurance, duration_s: 1.5}\n", "", ["needs returns"]),
        (
            "[15, 35, 30, 20, 0, 0]",
            "[15, 35, 30, 20, 0]",
            ["keyframes.1.joints", "too few values: item 6 is missing"],
        ),
        (
            "interpolation: smooth",
            "interpolation: cubic",
            ["interpolation", "'linear' or 'smooth'"],
        ),
        ("interpolation: smooth", "interpolaton: smooth", ["interpolaton", "unknown key"]),
    ],
)
def test_bad_motion_files(tmp_path: Path, old: str, new: str, words: list[str]) -> None:
    path = write_motion(tmp_path, "escape", old, new)
    result = run_cli("motions", "validate", str(path))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert str(path) in result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


def test_profile_slot_of_the_wrong_kind(tmp_path: Path) -> None:
    text = DEFAULT_PROFILE.read_text().replace(
        "high: {endurance: jitter,", "high: {endurance: strike,"
    )
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = run_cli("profiles", "validate", str(path))
    assert (
        result.returncode == 2
        and "motions.high.endurance: strike is an avoidance motion" in result.stderr
    )


def test_replay_fills_targets_and_speed(tmp_path: Path) -> None:
    out = tmp_path / "f.csv"
    assert (
        run_cli(
            "replay", str(EXAMPLES / "friend_hand_stays.csv"), "-d", "high", "--out", str(out)
        ).returncode
        == 0
    )
    from avoidctl.records.frame_log import read_frames

    rows = list(read_frames(out))
    neutral = [0.0, -10.0, -50.0, -30.0, 0.0, 0.0]
    for row in rows:
        target = [float(row[f"target_j{j}"]) for j in range(1, 7)]
        assert 1 <= int(row["speed"]) <= 80
        if row["phase"] == "idle" and int(row["frame"]) < 25:
            assert target == neutral and row["speed"] == "20"
    assert any(row["motion"] == "strike" and float(row["target_j2"]) < -30 for row in rows)


def test_motions_list_and_show() -> None:
    rows = json.loads(run_cli("motions", "list", "--json").stdout)
    by_name = {r["name"]: r for r in rows}
    for name in MOTIONS:
        assert by_name[name]["dominance"] == [DOMINANCE_OF[name]]
        assert by_name[name]["duration_s"] > 0
    assert by_name["strike"]["kind"] == "avoidance" and by_name["jitter"]["kind"] == "endurance"
    shown = json.loads(run_cli("motions", "show", "strike", "--json").stdout)
    assert shown["approaches_person"] and len(shown["keyframes"]) == 4
    text = run_cli("motions", "show", "jitter").stdout
    assert "keyframes" in text and "J6" in text


@pytest.mark.parametrize("suffix", [".png", ".svg", ".gif"])
def test_preview_writes_a_valid_image(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"strike{suffix}"
    result = run_cli("motions", "preview", "strike", "--intensity", "0.7", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = out.read_bytes()
    if suffix == ".png":
        assert data.startswith(b"\x89PNG\r\n\x1a\n")
    elif suffix == ".svg":
        assert b"<svg" in data[:2000] and data.rstrip().endswith(b"</svg>")
    else:
        from PIL import Image

        with Image.open(out) as image:
            assert image.format == "GIF" and image.n_frames > 20


def test_preview_figure_has_joint_lines_and_stick_figures() -> None:
    from avoidctl.analysis.figures.motion import motion_figure

    pipe = pipeline("friend", "high")
    commands = sample(pipe.animator, "avoidance", 1.0, 1.0)
    fig = motion_figure("t", commands, [0.0, 0.3, 1.7], pipe.animator.neutral)
    angles, side, top = fig.axes[:3]
    assert len(angles.get_lines()) >= 6 and angles.get_xlabel() == "time (s)"
    assert len(side.get_lines()) == 4 and len(top.get_lines()) == 4  # neutral + 3 keyframes
    assert any("sensor" in t.get_text() for t in side.texts)


def test_preview_without_matplotlib_says_how_to_install(tmp_path: Path) -> None:
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "sys.argv = ['avoidctl', 'motions', 'preview', 'strike', '--out', 'x.png']\n"
        "from avoidctl.cli import main; main()"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True
    )
    assert result.returncode == 2 and "pip install 'avoidctl[plot]'" in result.stderr
    assert not (tmp_path / "x.png").exists()
