"""Relationships on a continuous scale (issue 14, item 5): each relationship has a
closeness in [0, 1], `--relationship` takes a name or a number, and between two
neighbours every parameter is interpolated (ln a, b and ln e_th linearly, the rest
linearly). At a named closeness the frames are the name's, bit for bit; the first
avoidance at a fixed distance moves monotonically with closeness; run, replay, sweep,
the sidecar and the JSON all take the number.

Real YAML, real CLI processes, real CSV files; the order of the shipped default profile
these walks rely on (stranger latest, partner soonest) is tests/test_relationship_order.py.
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest

import avoidctl.config.closeness as closeness
from avoidctl.analysis.replay.stepping import replay
from avoidctl.analysis.sweep.grid import build_grid, parse_param
from avoidctl.analysis.sweep.simulate import run_sweep
from avoidctl.config.closeness import relationship_at
from avoidctl.config.pipeline import Pipeline, Setup, load
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.distance_log import read_distance_log
from avoidctl.step.model import momentary_dislike
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName
from conftest import DEFAULT_PROFILE, EXAMPLES, NEVER, first_avoidance, run_cli
from harness import NEUTRAL, finish, hand_at, rows, start_run

DEFAULT_TEXT = DEFAULT_PROFILE.read_text(encoding="utf-8")
LOG = EXAMPLES / "approach_retreat_glitches.csv"
STATS = ("first_avoid_frame", "avoid_count", "mean_intensity", "endurance_share")


def at(value: float) -> RelationshipChoice:
    return RelationshipChoice(closeness=value)


@pytest.fixture(scope="module")
def setup() -> Setup:
    return load(str(DEFAULT_PROFILE))


def edited(tmp_path: Path, old: str, new: str) -> Path:
    assert DEFAULT_TEXT.count(old) == 1, old
    path = tmp_path / "bad.yaml"
    path.write_text(DEFAULT_TEXT.replace(old, new), encoding="utf-8")
    return path


def line_of(path: Path, text: str) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, 1) if line.startswith(text))


FRIEND_CLOSENESS = "    closeness: 0.6666666666666666   # 2/3 (the default)"
PARTNER_CLOSENESS = "    closeness: 1             # the close end of the scale"


@pytest.mark.parametrize(
    ("old", "new", "line", "words"),
    [
        (
            FRIEND_CLOSENESS,
            "    closeness: 0.2",
            "  friend:",
            ["relationships.friend", "closeness 0.2 must be greater than the acquaintance's"],
        ),
        (
            PARTNER_CLOSENESS,
            "    closeness: 1.5",
            "    closeness: 1.5",
            ["relationships.partner.closeness", "less than or equal to 1"],
        ),
        (
            FRIEND_CLOSENESS,
            "    # closeness: left to its default, 2/3",
            None,
            [],
        ),
        (  # the friend's default (2/3) is not above a partner set below it
            PARTNER_CLOSENESS,
            "    closeness: 0.6",
            "  partner:",
            ["relationships.partner", "closeness 0.6 must be greater than the friend's 0.6667"],
        ),
    ],
)
def test_closeness_is_validated_with_file_and_line(
    tmp_path: Path, old: str, new: str, line: str | None, words: list[str]
) -> None:
    path = edited(tmp_path, old, new)
    result = run_cli("profiles", "validate", str(path))
    if line is None:  # a closeness left out is its default: the scale still rises
        assert result.returncode == 0, result.stderr
        return
    assert result.returncode == 2, result.stderr
    assert f"{path}:{line_of(path, line)}:" in result.stderr, result.stderr
    for word in words:
        assert word in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_replay_takes_a_closeness_and_the_json_holds_the_number() -> None:
    result = run_cli("replay", str(LOG), "-r", "0.5", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["relationship"] == 0.5
    named = json.loads(run_cli("replay", str(LOG), "-r", "Friend", "--json").stdout)
    assert named["relationship"] == "friend"  # names stay strings, in any case
    table = run_cli("replay", str(LOG), "-r", "0.5")
    assert table.returncode == 0 and "relationship closeness 0.5," in table.stdout


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["-r", "1.5"], "closeness 1.5 is outside [0, 1]"),
        (["-r", "-0.1"], "closeness -0.1 is outside [0, 1]"),
        (["-r", "nan"], "closeness nan is outside [0, 1]"),
        (["-r", "frend"], "nor a closeness in [0, 1]; did you mean 'friend'?"),
        (  # in [0, 1], but outside this profile's own scale
            ["--set", "stranger.closeness=0.2", "-r", "0.1"],
            "closeness 0.1 is outside profile default's scale, 0.2 (stranger) to 1",
        ),
    ],
)
def test_a_bad_relationship_is_exit_2_with_a_clear_message(args: list[str], said: str) -> None:
    result = run_cli("replay", str(LOG), *args)
    assert result.returncode == 2, result.stderr
    assert said in result.stderr
    assert "Traceback" not in result.stderr


def replayed(tmp_path: Path, name: str, *args: str) -> bytes:
    out = tmp_path / f"{name}.csv"
    result = run_cli("replay", str(LOG), "-d", "high", "--out", str(out), *args)
    assert result.returncode == 0, result.stderr
    return out.read_bytes()


def test_at_a_named_closeness_the_frames_are_the_names_byte_for_byte(tmp_path: Path) -> None:
    """The profile's friend moved to 0.5 by --set, then -r 0.5: the friend's frame CSV,
    byte for byte; the same for the default scale's 2/3 written out; a closeness a
    little off it is a blend, near but not the same."""
    moved = ["--set", "friend.closeness=0.5"]
    friend = replayed(tmp_path, "friend", *moved, "-r", "friend")
    assert replayed(tmp_path, "half", *moved, "-r", "0.5") == friend
    assert replayed(tmp_path, "two-thirds", "-r", repr(2 / 3)) == friend
    assert replayed(tmp_path, "off", "-r", "0.6667") != friend
    acquaintance = replayed(tmp_path, "acquaintance", "-r", "acquaintance")
    assert replayed(tmp_path, "third", "-r", repr(1 / 3)) == acquaintance
    assert replayed(tmp_path, "stranger", "-r", "0") == replayed(tmp_path, "s", "-r", "stranger")
    assert replayed(tmp_path, "partner", "-r", "1") == replayed(tmp_path, "p", "-r", "partner")


def test_between_two_neighbours_n_is_their_geometric_blend(setup: Setup) -> None:
    """Halfway from acquaintance (1/3) to friend (2/3): n(d) = sqrt(n0(d) n1(d)) inside
    both personal spaces, e_th = sqrt(e_th0 e_th1), and personal space, e_max, the
    gains their means; a decay both share stays that decay exactly."""
    p = setup.loaded.profile
    acq, friend = p.relationships.acquaintance, p.relationships.friend
    mid = relationship_at(p, at(0.5))
    (a0, b0), (a1, b1), (a, b) = acq.curve(), friend.curve(), mid.curve()
    assert math.log(a) == pytest.approx((math.log(a0) + math.log(a1)) / 2, rel=1e-12)
    assert b == pytest.approx((b0 + b1) / 2, rel=1e-12)
    pipes = [
        Pipeline.build(setup, RelationshipName(r), Dominance.medium)
        for r in ("acquaintance", "friend")
    ]
    half = Pipeline.build(setup, at(0.5), Dominance.medium)
    for d in (0.0, 5.0, 20.0, 45.5, 75.0):
        n0, n1 = (momentary_dislike(d, pipe.params) for pipe in pipes)
        assert momentary_dislike(d, half.params) == pytest.approx(math.sqrt(n0 * n1), rel=1e-12)
    assert mid.tolerance == pytest.approx(math.sqrt(acq.tolerance * friend.tolerance), rel=1e-12)
    assert mid.max_dislike == pytest.approx((acq.max_dislike + friend.max_dislike) / 2)
    assert mid.personal_space_cm == pytest.approx((122 + 76) / 2)
    assert mid.amplitude_gain == pytest.approx((0.85 + 1.0) / 2)
    assert mid.speed_gain == pytest.approx((0.9 + 1.0) / 2)
    assert half.params.decay == p.decay == 0.7
    assert half.params.idle_floor == p.idle_floor * mid.tolerance
    av = half.animator.avoidance
    assert av.speed_gain == mid.speed_gain and av.amplitude_gain == mid.amplitude_gain
    # a quarter of the way: weights 3/4 and 1/4, in the logs for n
    quarter = relationship_at(p, at(1 / 3 + 1 / 12))
    assert math.log(quarter.curve()[0]) == pytest.approx(0.75 * math.log(a0) + 0.25 * math.log(a1))
    assert quarter.max_dislike == pytest.approx(0.75 * 2.5 + 0.25 * 3.0)


def test_the_approach_keys_are_interpolated_linearly(setup: Setup) -> None:
    setup = load(str(DEFAULT_PROFILE), ["friend.approach_gain=1", "friend.approach_ref_cm_s=50"])
    params = Pipeline.build(setup, at(0.5), Dominance.medium).params
    assert params.approach_gain == pytest.approx(0.5)  # from the acquaintance's 0
    assert params.approach_ref_cm_s == pytest.approx(75)  # from its default 100


DISTANCES_CM = (5, 10, 15, 20, 22, 25, 30, 35, 40, 45, 50, 55, 60)
STEPS = [k / 100 for k in range(101)]


def walk(setup: Setup, distance_cm: float) -> list[float]:
    return [first_avoidance(Pipeline.build(setup, at(c)), distance_cm) for c in STEPS]


@pytest.mark.parametrize("distance_cm", DISTANCES_CM)
def test_the_first_avoidance_comes_no_later_as_closeness_grows(
    setup: Setup, distance_cm: float
) -> None:
    """Closeness 0 to 1 by 0.01: the first avoidance at a fixed distance never comes
    later for the closer (the shipped order: the stranger latest, the partner soonest),
    and at the named closenesses it is the name's."""
    first = walk(setup, distance_cm)
    wrong = [
        f"closeness {STEPS[k]:.2f}: {first[k]}, {STEPS[k + 1]:.2f}: {first[k + 1]}"
        for k in range(len(STEPS) - 1)
        if first[k + 1] > first[k]
    ]
    assert not wrong, "\n".join(wrong)
    ends = [Pipeline.build(setup, r) for r in (RelationshipName.stranger, RelationshipName.partner)]
    assert [first[0], first[-1]] == [first_avoidance(pipe, distance_cm) for pipe in ends]


def test_the_walk_is_not_trivially_flat(setup: Setup) -> None:
    """At 22 cm the stranger never avoids and the partner does at once: the walk passes
    through many first-avoidance times, not one."""
    first = walk(setup, 22)
    assert first[0] == NEVER and first[-1] < 5
    assert len(set(first)) > 8


def test_linear_e_th_would_not_be_monotone(setup: Setup, monkeypatch: pytest.MonkeyPatch) -> None:
    """Why ln e_th: with e_th itself interpolated linearly, the first avoidance at 22 cm
    goes 17 -> 18 -> 22 -> never past the acquaintance's closeness, on toward the friend
    who avoids there at frame 4 (a colleague's finding, kept as the reason)."""
    blend = closeness.blend

    def linear_tolerance(p, r0, r1, t, c):  # type: ignore[no-untyped-def]
        mixed = blend(p, r0, r1, t, c)
        return mixed.model_copy(update={"tolerance": (1 - t) * r0.tolerance + t * r1.tolerance})

    monkeypatch.setattr(closeness, "blend", linear_tolerance)
    first = walk(setup, 22)
    assert first[33:37] == [17, 18, 22, NEVER]
    assert first_avoidance(Pipeline.build(setup, RelationshipName.friend), 22) == 4


def walk_log(path: Path, frames: int, seed: int) -> Path:
    """A person wandering near the sensor, with blanks and glitches."""
    rng = random.Random(seed)
    d = rng.uniform(20, 120)
    lines = ["distance_cm"]
    for _ in range(frames):
        d = min(max(d + rng.gauss(0, 6), 1), 300)
        roll = rng.random()
        lines.append("" if roll < 0.02 else "0" if roll < 0.03 else f"{d:.2f}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_sweep_over_closeness_equals_replay_at_each_value(tmp_path: Path) -> None:
    """closeness is swept like a profile key: each combination's pipeline is built at it,
    and its figures are replay's at that closeness, exactly."""
    logs = [read_distance_log(walk_log(tmp_path / f"walk{i}.csv", 1200, seed=i)) for i in range(2)]
    params = [parse_param("closeness=0:1:0.05"), parse_param("decay=0.6,0.8")]
    grid = build_grid(load(str(DEFAULT_PROFILE)), params, None, Dominance.high)
    sweep_rows = list(run_sweep(grid, logs))
    assert len(sweep_rows) == 2 * 21 * 2
    assert len({r["avoid_count"] for r in sweep_rows}) > 3  # closeness makes a difference
    by_log = {str(log.path): log for log in logs}
    for row in sweep_rows:
        pipe = Pipeline.build(
            load(str(DEFAULT_PROFILE), [f"decay={row['decay']}"]),
            at(float(row["closeness"])),
            Dominance.high,
        )
        stats = replay(pipe, by_log[row["log"]]).stats()
        assert {k: row[k] for k in STATS} == {k: stats[k] for k in STATS}, row


def test_sweep_closeness_on_the_command_line_equals_replay(tmp_path: Path) -> None:
    log = walk_log(tmp_path / "walk.csv", 500, seed=7)
    sweep = run_cli("sweep", str(log), "--param", "closeness=0:1:0.25", "--json")
    assert sweep.returncode == 0, sweep.stderr
    found = json.loads(sweep.stdout)
    assert [row["closeness"] for row in found] == [0, 0.25, 0.5, 0.75, 1]
    for row in found:
        again = run_cli("replay", str(log), "-r", str(row["closeness"]), "--json")
        assert {k: row[k] for k in STATS} == {k: json.loads(again.stdout)[k] for k in STATS}
    both = run_cli("sweep", str(log), "-r", "friend", "--param", "closeness=0,1")
    assert both.returncode == 2 and "leave out --relationship" in both.stderr
    neither = run_cli("sweep", str(log), "--param", "decay=0.5")
    assert neither.returncode == 2 and "give --relationship" in neither.stderr
    out_of_range = run_cli("sweep", str(log), "--param", "closeness=0:2:0.5")
    assert out_of_range.returncode == 2 and "closeness=1.5" in out_of_range.stderr
    assert "a closeness is a number in [0, 1]" in out_of_range.stderr
    # and -r takes a number on a sweep too
    numbered = run_cli("sweep", str(log), "-r", "0.5", "--param", "decay=0.7", "--json")
    assert numbered.returncode == 0, numbered.stderr
    half = json.loads(run_cli("replay", str(log), "-r", "0.5", "--json").stdout)
    assert {k: json.loads(numbered.stdout)[0][k] for k in STATS} == {k: half[k] for k in STATS}


def test_compare_relationship_is_still_the_four_names() -> None:
    result = run_cli("replay", str(LOG), "--compare", "relationship", "-d", "low", "--json")
    assert result.returncode == 0, result.stderr
    assert [row["relationship"] for row in json.loads(result.stdout)] == [
        r.value for r in RelationshipName
    ]
    by_dominance = run_cli("replay", str(LOG), "--compare", "dominance", "-r", "0.5", "--json")
    assert {row["relationship"] for row in json.loads(by_dominance.stdout)} == {0.5}


COMPARED = ("n", "s", "phase", "motion", "intensity", "event", "speed")


def test_a_run_at_a_closeness_records_it_and_replays_under_it(tmp_path: Path) -> None:
    """`run -r 0.5` on the virtual devices: the sidecar holds the number, and replay of
    the log with no -r gives the run's frames; -r friend on top gives others."""
    log = tmp_path / "run.csv"
    with (
        VirtualArduino(hand_at(20.0), noise=True) as sensor,
        VirtualMyCobot(angles=NEUTRAL) as arm,
    ):
        proc = start_run(sensor.path, arm.path, log, "-r", "0.5", "--duration", "4")
        code, _out, err = finish(proc)
    assert code == 0, err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["relationship"] == 0.5
    ran = rows(log)
    assert any(r["event"] == "avoid" for r in ran)
    out = tmp_path / "replayed.csv"
    result = run_cli("replay", str(log), "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    again = rows(out)
    assert len(again) == len(ran) > 0
    for a, b in zip(ran, again, strict=True):
        for column in COMPARED:
            assert a[column] == b[column], (a["frame"], column, a[column], b[column])
    shown = json.loads(run_cli("replay", str(log), "--json", cwd=tmp_path).stdout)
    assert shown["relationship"] == 0.5
    other = json.loads(run_cli("replay", str(log), "-r", "friend", "--json", cwd=tmp_path).stdout)
    assert other["relationship"] == "friend" and other["max_s"] != shown["max_s"]
    # a sidecar's closeness outside [0, 1] is the sidecar's error, named
    side["relationship"] = 1.5
    log.with_suffix(".run.json").write_text(json.dumps(side))
    broken = run_cli("replay", str(log), cwd=tmp_path)
    assert broken.returncode == 2 and "relationship" in broken.stderr
    assert str(log.with_suffix(".run.json")) in broken.stderr


def test_profiles_curves_draws_the_family(tmp_path: Path) -> None:
    out = tmp_path / "curves.png"
    result = run_cli("profiles", "curves", "--closeness-steps", "3", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from avoidctl.analysis.figures.curves import curves_figure

    family = [(0.5, 0.6, -0.015, 99.0), (0.9, 0.4, -0.02, 50.0)]
    fig = curves_figure([("friend", 0.5, -0.02, 76.0)], (2, 450), "t", family)
    lines = fig.axes[0].get_lines()
    assert len([line for line in lines if line.get_linewidth() == 0.7]) == 2
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0].startswith("in between, by closeness") and len(labels) == 2
