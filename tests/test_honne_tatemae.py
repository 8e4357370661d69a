"""Honne and tatemae (issue 15, part 1): an audience changes what the robot shows, never
what it feels; with nobody watching, or the profile's expression off, every frame is
the paper's model's."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from avoidctl.config.pipeline import Pipeline
from avoidctl.records.distance_log import read_distance_log
from avoidctl.step.model import AVOIDANCE, MASKED, Frames
from conftest import DEFAULT_PROFILE, EXAMPLES, pipeline, run_cli
from harness import assert_arm_safe, finish, hand_at, rows, start_run

ON = ["expression.enabled=true"]
CLOSE = [400.0] * 5 + [3.0] * 80 + [400.0] * 40  # a stranger's hand at the sensor, 8 s


def frames_of(pipe: Pipeline, readings: list[float | None], audience: int | list[int]) -> Frames:
    watching = [audience] * len(readings) if isinstance(audience, int) else audience
    return pipe.advance(pipe.start(), readings, watching)[1]


def records(frames: Frames) -> list[object]:
    return [frames.frame(i) for i in range(len(frames))]


@pytest.mark.parametrize("relationship", ["stranger", "acquaintance", "friend", "partner"])
def test_nobody_watching_shows_exactly_what_is_felt(relationship: str) -> None:
    """Both example logs: with expression on and audience 0, every frame (all columns,
    the felt ones and the targets too) is the frame of the profile with it off."""
    off, on = pipeline(relationship), pipeline(relationship, overrides=ON)
    assert off.params.expression is None and on.params.expression is not None
    for log in sorted(EXAMPLES.glob("*.csv")):
        readings = read_distance_log(log).readings
        _, frames_off, commands_off = off.advance(off.start(), readings)
        _, frames_on, commands_on = on.advance(on.start(), readings, [0] * len(readings))
        assert records(frames_on) == records(frames_off)
        assert np.array_equal(commands_on.targets, commands_off.targets)
        assert (frames_on.phase == frames_on.felt_phase).all()


@pytest.mark.parametrize("audience", [1, 2, 3])
def test_before_an_audience_a_stranger_is_avoided_only_in_private(audience: int) -> None:
    """The stranger's s passes e_th (a felt avoidance) but not the raised public
    threshold: no avoidance is shown, the masked motion plays instead, and the private
    state (s, the felt phases) is the very one nobody watching gives."""
    pipe = pipeline("stranger", overrides=ON)
    alone, watched = frames_of(pipe, CLOSE, 0), frames_of(pipe, CLOSE, audience)
    assert alone.fired.any() and (alone.phase == AVOIDANCE).any()
    assert np.array_equal(watched.s, alone.s)
    assert np.array_equal(watched.felt_phase, alone.felt_phase)
    assert watched.felt_fired.any()
    assert not (watched.phase == AVOIDANCE).any()
    masked = watched.phase == MASKED
    assert masked.any() and (watched.felt_phase[masked] == AVOIDANCE).all()
    assert watched.frame(int(np.flatnonzero(watched.fired)[0])).motion == "glance_away"


def test_the_public_avoidance_comes_later_and_the_endurance_shows_less() -> None:
    """Before a friend (a small raise) the avoidance is shown, later than it is felt;
    the endurance shown is the felt intensity times 1 - (1 - shown) * w."""
    pipe = pipeline("friend", overrides=ON)
    readings = [400.0] * 5 + [25.0] * 100
    alone, watched = frames_of(pipe, readings, 0), frames_of(pipe, readings, 1)
    first_felt = int(np.flatnonzero(alone.fired)[0])
    assert int(np.flatnonzero(watched.felt_fired)[0]) == first_felt
    shown = np.flatnonzero(watched.fired & (watched.phase == AVOIDANCE))
    assert len(shown) and shown[0] > first_felt
    ex = pipe.params.expression
    assert ex is not None
    weight = (1 / ex.audience_full) ** ex.audience_exponent
    enduring = (watched.phase == 1) & (watched.felt_phase == 1)
    assert enduring.any()
    expected = watched.felt_intensity[enduring] * (1 - (1 - ex.shown) * weight)
    assert np.allclose(watched.intensity[enduring], expected, rtol=1e-12)


@settings(max_examples=40)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.none(), st.floats(min_value=0, max_value=120)),
            st.integers(min_value=0, max_value=4),
        ),
        min_size=1,
        max_size=160,
    ),
    st.sampled_from(["stranger", "acquaintance", "friend", "partner", "0.5"]),
    st.sampled_from([[], ["after_avoidance={mode: discharge, factor: 0.3}"]]),
    st.lists(st.integers(min_value=1, max_value=50), max_size=5),
)
def test_frame_by_frame_and_block_by_block_agree_with_an_audience_and_strain(
    frames: list[tuple[float | None, int]], relationship: str, extra: list[str], sizes: list[int]
) -> None:
    """The live loop steps one frame at a time, replay a block at a time: with an
    audience changing, masking and strain on, both give the very same frames, targets
    and state (the run's log replays exactly)."""
    from avoidctl.config.pipeline import load
    from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName

    setup = load(
        str(DEFAULT_PROFILE), [*ON, "long_term.enabled=true", "long_term.gain_per_s=0.2", *extra]
    )
    rel = (
        RelationshipChoice(closeness=0.5)
        if relationship == "0.5"
        else RelationshipChoice(name=RelationshipName(relationship))
    )
    pipe = Pipeline.build(setup, rel, Dominance.high)
    readings, audience = [r for r, _ in frames], [a for _, a in frames]
    whole_state, whole, whole_commands = pipe.advance(pipe.start(), readings, audience)
    state, one_by_one, commands, at = pipe.start(), [], [], 0
    for size in [*sizes, len(readings)]:
        if at >= len(readings):
            break
        state, block, played = pipe.advance(
            state, readings[at : at + size], audience[at : at + size]
        )
        one_by_one += records(block)
        commands += [played.command(i) for i in range(len(played))]
        at += size
    assert one_by_one == records(whole)
    assert commands == [whole_commands.command(i) for i in range(len(whole))]
    assert state == whole_state


def test_the_audience_column_of_a_log_masks_and_the_frame_log_replays_it(
    tmp_path: Path,
) -> None:
    """replay reads ``audience`` from a distance log, writes it with the felt columns, and
    its frame log replays to the same bytes; the summary counts felt, shown and masked
    avoidances apart; --audience N replaces the column for the whole log."""
    log = tmp_path / "watched.csv"
    with log.open("w", newline="") as handle:
        out = csv.writer(handle, lineterminator="\n")
        out.writerow(["time_s", "distance_cm", "audience"])
        out.writerows([(i + 1) / 10, d, 0 if i < 40 else 2] for i, d in enumerate(CLOSE))
    sets = ["-r", "stranger", "--set", ON[0]]
    frames = tmp_path / "frames.csv"
    done = run_cli("replay", str(log), *sets, "--out", str(frames), "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["felt_avoid_count"] == 2 and summary["masked_count"] == 1
    assert summary["avoid_count"] == 1 and summary["avoidances"][0]["time_s"] < 4.0
    written = rows(frames)
    assert [int(r["audience"]) for r in written] == [0] * 40 + [2] * (len(CLOSE) - 40)
    assert {r["felt_phase"] for r in written if r["phase"] == "masked"} == {"avoidance"}
    again = tmp_path / "again.csv"
    assert run_cli("replay", str(frames), *sets, "--out", str(again)).returncode == 0
    assert again.read_bytes() == frames.read_bytes()
    nobody = json.loads(run_cli("replay", str(log), *sets, "--json", "--audience", "0").stdout)
    assert nobody["masked_count"] == 0 and nobody["avoid_count"] == nobody["felt_avoid_count"]


def test_compare_audience_replays_nobody_one_and_three_watching() -> None:
    log = str(EXAMPLES / "approach_retreat_glitches.csv")
    done = run_cli(
        "replay", log, "-r", "stranger", "--set", ON[0], "--compare", "audience", "--json"
    )
    assert done.returncode == 0, done.stderr
    table = {row["setting"]: row for row in json.loads(done.stdout)}
    assert list(table) == ["audience 0", "audience 1", "audience 3"]
    assert table["audience 0"]["masked_count"] == 0
    assert table["audience 1"]["felt_avoid_count"] == table["audience 0"]["felt_avoid_count"]
    assert table["audience 1"]["avoid_count"] < table["audience 0"]["avoid_count"]


def test_a_bad_audience_cell_or_masked_motion_is_named(tmp_path: Path) -> None:
    log = tmp_path / "bad.csv"
    log.write_text("distance_cm,audience\n30,0\n30,-1\n")
    done = run_cli("replay", str(log))
    assert done.returncode == 2
    assert f"{log}:3: audience: expected how many people watch" in done.stderr
    profile = tmp_path / "mine.yaml"
    text = DEFAULT_PROFILE.read_text().replace(
        "enabled: false            # the paper's model: what is shown",
        "enabled: true  # what is shown",
        1,
    )
    profile.write_text(
        text.replace("masked_motion: glance_away", "masked_motion: deep_breathing", 1)
    )
    done = run_cli("profiles", "validate", str(profile))
    assert done.returncode == 2
    line = next(
        i
        for i, t in enumerate(profile.read_text().splitlines(), 1)
        if "deep_breathing" in t and "masked" in t
    )
    assert f"{profile}:{line}:" in done.stderr and "not avoidance" in done.stderr, done.stderr


def test_sweep_refuses_what_it_does_not_compute() -> None:
    log = str(EXAMPLES / "friend_hand_stays.csv")
    done = run_cli("sweep", log, "-r", "friend", "--param", "decay=0.6,0.7", "--set", ON[0])
    assert done.returncode == 2 and "expression on" in done.stderr, done.stderr


def test_a_run_logs_its_audience_and_replays_as_it_ran(tmp_path: Path) -> None:
    """``run --audience 2`` before a stranger: the audience is in every frame and the
    sidecar, the masked motion plays (within the envelope), and the log replays to the
    run's very frames."""
    from avoidctl.devices.virtual.arduino import VirtualArduino
    from avoidctl.devices.virtual.mycobot import VirtualMyCobot
    from harness import NEUTRAL

    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(3.0), noise=False) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        proc = start_run(
            sensor.path,
            arm.path,
            log,
            "-r",
            "stranger",
            "--audience",
            "2",
            "--set",
            ON[0],
            "--duration",
            "4",
        )
        code, _out, err = finish(proc)
        assert code == 0, err
        assert_arm_safe(arm)  # the masked motion too, through the envelope
    ran = rows(log)
    assert {r["audience"] for r in ran} == {"2"}
    assert "masked" in {r["phase"] for r in ran} and "avoidance" in {r["felt_phase"] for r in ran}
    assert json.loads(log.with_suffix(".run.json").read_text())["audience"] == 2
    again = tmp_path / "again.csv"
    done = run_cli("replay", str(log), "--out", str(again))
    assert done.returncode == 0, done.stderr
    model = [
        "frame",
        "distance_cm",
        "n",
        "s",
        "phase",
        "motion",
        "intensity",
        "event",
        "audience",
        "felt_phase",
        "felt_intensity",
    ]
    assert [[r[c] for c in model] for r in rows(again)] == [[r[c] for c in model] for r in ran]


def test_the_figure_draws_the_public_threshold_the_audience_raised(tmp_path: Path) -> None:
    """A stranger's hand with three people watching, then none: the figure's public e_th
    is e_th_eff x (1 + threshold_raise) while they watch and e_th_eff after; nobody
    watching at all, the line is not drawn."""
    pytest.importorskip("matplotlib")
    from avoidctl.analysis.figures.dislike import dislike_figure
    from avoidctl.analysis.replay.stepping import trace

    log = tmp_path / "log.csv"
    watched = [3] * 60 + [0] * (len(CLOSE) - 60)
    cells = zip(CLOSE, watched, strict=True)
    log.write_text("distance_cm,audience\n" + "".join(f"{d},{a}\n" for d, a in cells))
    pipe = pipeline("stranger", overrides=ON)
    raise_ = pipe.params.expression.threshold_raise
    _, drawn = trace(pipe, read_distance_log(log), "watched")
    e_th = pipe.params.tolerance
    assert drawn.tolerance_public[:60] == [e_th * (1 + raise_)] * 60
    assert drawn.tolerance_public[60:] == [e_th] * (len(CLOSE) - 60)
    label = "public $e_{th}$ (raised by the audience)"
    figure = dislike_figure(drawn, "watched")
    line = next(x for x in figure.axes[2].get_lines() if x.get_label() == label)
    assert list(line.get_ydata()) == drawn.tolerance_public
    assert figure.axes[2].get_ylim()[1] > max(drawn.tolerance_public)  # on the plot
    alone = tmp_path / "alone.csv"
    alone.write_text("distance_cm\n" + "".join(f"{d}\n" for d in CLOSE))
    _, unwatched = trace(pipe, read_distance_log(alone), "alone")
    assert unwatched.tolerance_public == []
    labels = [x.get_label() for x in dislike_figure(unwatched, "alone").axes[2].get_lines()]
    assert label not in labels


def test_replay_says_when_an_audience_changes_nothing(tmp_path: Path) -> None:
    """Someone watching, from --audience or the log's own column, with the expression off:
    a note on stderr (the output as without). Nobody watching (a run's log has the column,
    all 0), or the expression on: no note."""
    note = "the audience changes nothing: profile default has expression off"
    watched = tmp_path / "watched.csv"
    watched.write_text("distance_cm,audience\n" + "".join(f"{d},2\n" for d in CLOSE))
    alone = tmp_path / "alone.csv"
    alone.write_text("distance_cm,audience\n" + "".join(f"{d},0\n" for d in CLOSE))
    plain = run_cli("replay", str(alone), "-r", "stranger", "--json")
    cases = [
        (["replay", str(alone), "--audience", "3"], True),
        (["replay", str(watched)], True),
        (["replay", str(alone)], False),
        (["replay", str(watched), "--set", "expression.enabled=true"], False),
    ]
    for args, said in cases:
        done = run_cli(*args, "-r", "stranger", "--json")
        assert done.returncode == 0, done.stderr
        assert (note in done.stderr) == said, (args, done.stderr)
        if said:
            assert done.stdout == plain.stdout
