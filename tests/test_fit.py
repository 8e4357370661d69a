"""`avoidctl fit`: trials made from known constants (random approaches written as real
distance logs, observed = the model's first avoidance plus noise) are fitted by the command
as a user runs it, and the constants come back within their intervals."""

from __future__ import annotations

import datetime
import functools
import importlib.util
import json
import math
import random
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from avoidctl.analysis.fit.replayer import Replayer
from avoidctl.analysis.fit.space import Axis
from avoidctl.analysis.fit.table import FitTask
from avoidctl.analysis.fit.trials import Trial, read_trial_log, read_trials
from avoidctl.config.pipeline import Pipeline, Setup, load
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import RelationshipName
from conftest import DEFAULT_PROFILE, run_cli

FRIEND = RelationshipName.friend

NOISE_S = 0.15
REACTION_S = 0.25
TRUE = {"tolerance": 1.1, "decay": 0.75}


def approach(rng: random.Random) -> list[float]:
    """A hand coming in slowly from 1-1.3 m to 5-35 cm, staying 1-5 s, leaving."""
    far, near = rng.uniform(100, 130), rng.uniform(5, 35)
    speed, hold = rng.uniform(15, 60), int(rng.uniform(1, 5) * 10)
    way = [round(far - speed * 0.1 * i, 1) for i in range(int((far - near) / speed * 10))]
    return [400.0] * 3 + way + [round(near, 1)] * hold + way[::-1][-10:] + [400.0] * 3


@functools.cache
def _setup(overrides: tuple[str, ...]) -> Setup:
    return load("default", list(overrides))


def first_avoidance_s(log: Path, overrides: list[str]) -> float | None:
    """The model's first avoidance on a friend's log as the fit predicts it (its own
    replay of the log), so that trials made from known constants are the fit's model
    exactly, plus what the test adds."""
    trial = Trial(read_trial_log(log, Problem("", str(log))), None, "", FRIEND, str(log))
    task = FitTask(_setup(tuple(overrides)), FRIEND, [], [trial], 0.0)
    moment = float(Replayer(task).predicted(np.empty(0))[0])
    return None if math.isnan(moment) else moment


def held(rng: random.Random) -> list[float]:
    """A hand coming in to about 30 cm and staying there 4 s, every time alike (as --sim's
    scene does): the crossing time is all that a trial says of tolerance and decay."""
    way = [round(120 - 9.0 * i + rng.gauss(0, 0.5), 1) for i in range(10)]
    return [400.0] * 3 + way + [round(30 + rng.gauss(0, 0.5), 1) for _ in range(40)] + [400.0] * 3


def make_trials(
    folder: Path,
    count: int,
    overrides: list[str],
    seed: int,
    participant: str = "",
    reaction_s: float = 0.0,
    scene: Callable[[random.Random], list[float]] = approach,
) -> list[tuple[str, list[float], float | None, str]]:
    """(log name, distances, observed time or None, participant), each log written: the
    observed time is the mark of a person reacting ``reaction_s`` late, give or take
    NOISE_S."""
    rng = random.Random(seed)
    out = []
    for i in range(count):
        distances = scene(rng)
        name = f"{participant or 'trial'}-{seed}-{i:03d}.csv"
        (folder / name).write_text("distance_cm\n" + "\n".join(map(repr, distances)) + "\n")
        t = first_avoidance_s(folder / name, overrides)
        late = reaction_s + rng.gauss(0, NOISE_S)
        observed = None if t is None else round(max(t + late, 0.0), 3)
        out.append((name, distances, observed, participant))
    return out


def write_table(path: Path, trials: list[tuple[str, list[float], float | None, str]]) -> None:
    rows = [f"{name},{'' if obs is None else obs},{who}" for name, _, obs, who in trials]
    path.write_text("log,observed_avoid_s,participant\n" + "\n".join(rows) + "\n")


def overrides_of(values: dict[str, float]) -> list[str]:
    return [f"friend.{key}={value!r}" for key, value in values.items()]


def test_fit_recovers_the_constants_predicts_held_out_trials_writes_and_draws(
    tmp_path: Path,
) -> None:
    """Marks a reaction time late, with noise: told the reaction (--reaction), the fit finds
    both constants within their intervals (the two correlate, but 40 varied approaches pin
    them both), and predicts held-out marks."""
    truth = overrides_of(TRUE)
    fitted_on = make_trials(tmp_path, 40, truth, seed=11, reaction_s=REACTION_S)
    held_out = make_trials(tmp_path, 15, truth, seed=2, reaction_s=REACTION_S)
    assert 5 <= sum(obs is None for *_, obs, _ in fitted_on) <= 30, "both kinds of trial"
    write_table(tmp_path / "trials.csv", fitted_on)
    mine = tmp_path / "personalities" / "mine.yaml"
    mine.parent.mkdir()
    shutil.copy(DEFAULT_PROFILE, mine)
    before = mine.read_text()
    plot = ("--plot", "fit.png") if importlib.util.find_spec("matplotlib") else ()
    result = run_cli(
        "fit", "trials.csv", "-r", "friend", "--params", "tolerance,decay", "--grid", "400",
        "--bootstrap", "100", "--reaction", repr(REACTION_S), "--write", "mine", *plot,
        "--json", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert list(out) == [
        "relationship", "params", "interval", "correlation", "correlations", "reaction_s",
        "rmse_s", "trials", "participants", "misses", "per_participant", "loss", "checks",
    ]  # fmt: skip
    assert out["interval"].startswith("bootstrap over trials, ") and out["interval"].endswith(
        "(no participant ids)"
    )
    assert {k: out["params"][k]["determined"] for k in TRUE} == dict.fromkeys(TRUE, True)
    assert (out["relationship"], out["trials"], out["per_participant"]) == ("friend", 40, [])
    assert (out["participants"], out["reaction_s"]) == (None, REACTION_S)
    [pair] = out["correlations"]
    assert pair["keys"] == ["tolerance", "decay"] and isinstance(pair["r"], float)
    for key, true in TRUE.items():
        value, (lo, hi) = out["params"][key]["value"], out["params"][key]["ci"]
        assert lo <= true <= hi, (key, true, lo, hi)
        assert lo <= value <= hi and hi - lo < 0.35 * true, (key, value, lo, hi)
    assert out["rmse_s"] < 2 * NOISE_S and out["misses"] <= 2
    fitted = {k: out["params"][k]["value"] for k in TRUE}
    errors, missed = [], 0
    for name, _, observed, _ in held_out:
        predicted = first_avoidance_s(tmp_path / name, overrides_of(fitted))
        if (predicted is None) != (observed is None):
            missed += 1
        elif predicted is not None and observed is not None:
            errors.append(predicted + REACTION_S - observed)
    assert missed <= 1 and len(errors) >= 5
    assert math.sqrt(sum(e * e for e in errors) / len(errors)) < 2 * NOISE_S
    # --write: the values in the user's profile, every comment kept, the data named
    after = mine.read_text()
    comments = [line.strip() for line in before.splitlines() if line.strip().startswith("#")]
    assert all(c in after for c in comments), "every comment kept"
    note = f"# fitted by avoidctl fit on {datetime.date.today().isoformat()}: tolerance, decay"
    assert note + " from trials.csv (40 trials, marks less a reaction of 0.25 s)" in after
    friend = load(str(mine)).loaded.profile.relationships.friend
    assert (friend.tolerance, friend.decay) == pytest.approx(tuple(fitted.values()))
    assert not plot or (tmp_path / "fit.png").stat().st_size > 10_000


def test_write_refuses_a_shipped_profile(tmp_path: Path) -> None:
    write_table(tmp_path / "trials.csv", make_trials(tmp_path, 3, [], seed=5))
    refused = run_cli("fit", "trials.csv", "--params", "decay", "--write", "default", cwd=tmp_path)
    assert refused.returncode == 2 and "shipped with avoidctl" in refused.stderr
    assert "`avoidctl profiles new NAME` and give --write NAME" in refused.stderr
    assert "Traceback" not in refused.stderr
    missing = run_cli("fit", "trials.csv", "--params", "decay", "--write", "nosuch", cwd=tmp_path)
    assert missing.returncode == 2 and "--write nosuch: no such profile" in missing.stderr
    assert "avoidctl profiles new nosuch" in missing.stderr


def test_per_participant_recovers_two_groups_with_different_tolerances(tmp_path: Path) -> None:
    low = make_trials(tmp_path, 15, ["friend.tolerance=0.6"], seed=13, participant="P1")
    high = make_trials(tmp_path, 15, ["friend.tolerance=1.1"], seed=4, participant="P2")
    write_table(tmp_path / "trials.csv", low + high)
    result = run_cli(
        "fit", "trials.csv", "--params", "tolerance", "--per-participant",
        "--bootstrap", "100", "--grid", "256", "--json", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    group = out["params"]["tolerance"]["value"]
    people = {p["participant"]: p for p in out["per_participant"]}
    assert list(people) == ["P1", "P2"] and [p["trials"] for p in people.values()] == [15, 15]
    for name, true in (("P1", 0.6), ("P2", 1.1)):
        estimate = people[name]["params"]["tolerance"]
        lo, hi = estimate["ci"]
        assert abs(estimate["value"] - true) < 0.1 * true and lo <= estimate["value"] <= hi
        assert abs(estimate["unpooled"] - true) < 0.1 * true, (name, estimate)
    p1, p2 = (people[name]["params"]["tolerance"]["ci"] for name in ("P1", "P2"))
    assert p1[1] < group < p2[0], "the group lies between the two, each told apart from it"


def test_a_bad_table_names_file_line_and_column_and_exits_2(tmp_path: Path) -> None:
    (tmp_path / "walk.csv").write_text("distance_cm\n" + "30\n" * 50)
    (tmp_path / "trials.csv").write_text(
        "log,observed_avoid_s,relationship\n"
        "walk.csv,0.7,friend\n"
        "walk.csv,soon,friend\n"
        "gone.csv,1.0,friend\n"
        "walk.csv,1.0,frend\n"
        "walk.csv,9.5,friend\n"
    )
    result = run_cli("fit", "trials.csv", "--params", "tolerance", cwd=tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    err = result.stderr
    assert "trials.csv:3: observed_avoid_s: 'soon' is not a time" in err
    assert "trials.csv:4: log: " in err and "gone.csv" in err and "file not found" in err
    assert "trials.csv:5: relationship: 'frend' is not a relationship" in err
    assert "trials.csv:6: observed_avoid_s: 9.5 s is after the end of its log (5 s)" in err


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("log,observed_avoid_s,participnt\n", "1: column 3 'participnt': unknown column (did you"),
        ("log,participant\n", "1: no observed_avoid_s column"),
        ("log,observed_avoid_s\nwalk.csv,1,extra\n", "2: 3 fields, but the header names 2"),
        ("log,observed_avoid_s\n", "2: no trials after the header"),
    ],
)  # fmt: skip
def test_a_bad_header_or_row_is_named(tmp_path: Path, text: str, expected: str) -> None:
    (tmp_path / "walk.csv").write_text("distance_cm\n30\n")
    table = tmp_path / "trials.csv"
    table.write_text(text)
    with pytest.raises(InputError) as caught:
        read_trials(table)
    assert f"{table}:{expected}" in str(caught.value)


def make_study_trials(tmp_path: Path) -> Path:
    """A study's trials as `study run` leaves them (a log and its sidecar with the run's
    settings, sensor calibration and marks, each mark where a robot with tolerance 1.1
    first avoids, give or take a reaction's noise), the second place incomplete; trials
    whose robot never avoids have no mark."""
    from avoidctl.config.study import load_study, new_study

    folder = tmp_path / "st"
    new_study(folder)
    text = (folder / "study.yaml").read_text()
    (folder / "study.yaml").write_text(
        text.replace("trials_per_condition: 1", "trials_per_condition: 6")
    )
    loaded = load_study(folder)
    calibration, truth = (0.75, 2.0), ["friend.tolerance=1.1"]
    setup = load(loaded.profile_ref(), truth)
    rng = random.Random(6)
    for participant in ("P01", "P02"):
        data = folder / "data" / participant
        data.mkdir(parents=True)
        for position, condition in enumerate(loaded.sequence(participant), start=1):
            if condition.name != "friend-medium":
                continue
            raw = [round((d - calibration[1]) / calibration[0], 1) for d in approach(rng)]
            pipe = Pipeline.build(setup, condition.relationship_choice(), None, calibration)
            fired = np.flatnonzero(pipe.advance(pipe.start(), list(raw))[1].fired)
            marks = (
                [
                    {
                        "frame": int(fired[0]) + 1,
                        "time_s": (int(fired[0]) + 1) / 10 + rng.gauss(0, NOISE_S),
                    }
                ]
                if len(fired)
                else []
            )
            log = data / f"{position:02d}-{condition.name}.csv"
            log.write_text("distance_raw_cm\n" + "\n".join(map(repr, raw)) + "\n")
            sidecar = {
                "log": log.name,
                "relationship": "friend",
                "dominance": "medium",
                "overrides": [],
                "calibration": {"scale": calibration[0], "offset_cm": calibration[1]},
                "source": setup.sources(),
                "frames": len(raw),
                "marks": marks,
                "study": {"complete": position != 2, "answers": {}},
            }
            log.with_suffix(".run.json").write_text(json.dumps(sidecar))
    return folder


def test_study_trials_are_observed_at_their_marks_under_their_runs_calibration(
    tmp_path: Path,
) -> None:
    """A study's complete trials: the fit replays each under its own sensor calibration
    and recovers the tolerance the marks were made with; the incomplete trial is left out
    and said, and so are the unmarked ones unless --unmarked no-avoid counts them as no
    avoidance wanted."""
    make_study_trials(tmp_path)
    fit = ("fit", "--study", "st", "--params", "tolerance", "--grid", "128", "--json")
    result = run_cli(*fit, "--unmarked", "no-avoid", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    lo, hi = out["params"]["tolerance"]["ci"]
    value = out["params"]["tolerance"]["value"]
    assert out["relationship"] == "friend" and lo <= 1.1 <= hi and abs(value - 1.1) < 0.05
    assert out["trials"] == 11 and out["misses"] == 0, out
    assert "left out: " in result.stderr and "02-friend-medium.csv: did not run to its end" in (
        result.stderr
    )
    marked = run_cli(*fit, cwd=tmp_path)
    assert marked.returncode == 0, marked.stderr
    unmarked = marked.stderr.count("no mark 1 (an unmarked trial is left out")
    assert unmarked > 0 and json.loads(marked.stdout)["trials"] == 11 - unmarked
    assert f"left out {unmarked + 1} trial(s); {11 - unmarked} fitted" in marked.stderr


def test_fit_reads_the_study_export_as_it_is(tmp_path: Path) -> None:
    """`study export --out trials.csv`, then `fit trials.csv`: the export's log paths are
    relative to the table, its other columns are read as a study's, and the fit is the
    one `fit --study` gives, whichever folder either runs in."""
    make_study_trials(tmp_path)
    (tmp_path / "out").mkdir()
    done = run_cli("study", "export", "st", "--out", "out/trials.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    fit = ("--params", "tolerance", "--grid", "128", "--json")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    table = run_cli("fit", str(tmp_path / "out" / "trials.csv"), *fit, cwd=elsewhere)
    study = run_cli("fit", "--study", "st", *fit, cwd=tmp_path)
    assert table.returncode == 0 and study.returncode == 0, table.stderr + study.stderr
    assert json.loads(table.stdout) == json.loads(study.stdout)
    assert "did not run to its end" in table.stderr and "no mark 1" in table.stderr


def test_write_says_which_value_a_changed_values_comment_described(tmp_path: Path) -> None:
    """``tolerance: 0.75  # the paper's value`` becomes ``tolerance: 1.1  # was 0.75 before
    avoidctl fit; the paper's value``; a second fit keeps that (it is still true); values
    not fitted keep their comments untouched."""
    from avoidctl.analysis.fit.write import write_fit

    mine = tmp_path / "mine.yaml"
    shutil.copy(DEFAULT_PROFILE, mine)
    before = mine.read_text().splitlines()
    decay = next(i for i, x in enumerate(before) if x.startswith("decay:"))
    friend = next(i for i, x in enumerate(before) if "e_th(friend)" in x)
    acquaintance = next(i for i, x in enumerate(before) if "e_th(acq)" in x)
    changes = [(("relationships", "friend", "tolerance"), 1.1), (("decay",), 0.8)]
    write_fit(mine, changes, "on a day: tolerance, decay from t.csv")
    after = [x for x in mine.read_text().splitlines() if not x.strip().startswith("# fitted")]
    assert after[friend].split("#", 1) == [
        before[friend].split("#", 1)[0].replace("0.75", "1.1 "),
        " was 0.75 before avoidctl fit; e_th(friend), the paper's value",
    ]
    assert after[decay].endswith(
        "# was 0.7 before avoidctl fit; c, the paper's example value (s_t = n_t + 0.7 s_{t-1})"
    )
    assert after[acquaintance] == before[acquaintance]
    write_fit(mine, [(("relationships", "friend", "tolerance"), 1.3)], "again")
    again = [x for x in mine.read_text().splitlines() if not x.strip().startswith("# fitted")]
    assert again[friend].startswith(before[friend].split("#", 1)[0].replace("0.75", "1.3 "))
    assert again[friend].endswith("# was 0.75 before avoidctl fit; e_th(friend), the paper's value")
    assert load(str(mine)).loaded.profile.relationships.friend.tolerance == 1.3


def test_an_interval_holds_its_estimate_and_says_when_the_data_do_not_determine_it() -> None:
    """The bootstrap's picks all on one side of the estimate (a refined point between the
    grid's cells): the interval is widened to hold it. An interval at a bound of the
    search, or over most of it, is "not determined"; with too few trials, no interval."""
    from avoidctl.analysis.fit.certainty import estimate

    axis = Axis("tolerance", "friend.tolerance", 0.75, 0.5, 1.5)  # linear: 1 unit = 1.0
    one_side = estimate(axis, 0.6, np.array([0.40, 0.45, 0.5, 0.5]), trials=10)
    assert one_side.ci is not None and one_side.ci[0] <= one_side.value <= one_side.ci[1]
    assert one_side.value == pytest.approx(1.1) and one_side.ci[1] == pytest.approx(1.1)
    assert one_side.undetermined is None
    at_bound = estimate(axis, 0.1, np.array([0.0, 0.05, 0.1, 0.2]), trials=10)
    assert at_bound.undetermined == "its interval reaches a bound of the search (widen --bounds)"
    wide = estimate(axis, 0.5, np.linspace(0.2, 0.9, 41), trials=10)
    assert wide.undetermined == "its interval covers 66 % of the range searched"
    few = estimate(axis, 0.5, np.array([0.5, 0.5]), trials=4)
    assert few.ci is None and few.undetermined == "too few trials (4) for an interval"
    assert few.as_json() == {
        "value": 1.0, "ci": None, "trials": 4, "participants": None, "determined": False,
        "why": "too few trials (4) for an interval",
    }  # fmt: skip


def test_write_refuses_a_value_the_data_do_not_determine(tmp_path: Path) -> None:
    """Bounds that keep the fit away from the truth (1.1): the tolerance ends at its bound,
    is reported as not determined, and --write leaves the profile as it was unless --force."""
    write_table(tmp_path / "trials.csv", make_trials(tmp_path, 12, ["friend.tolerance=1.1"], 5))
    mine = tmp_path / "personalities" / "mine.yaml"
    mine.parent.mkdir()
    shutil.copy(DEFAULT_PROFILE, mine)
    before = mine.read_text()
    fit = ("fit", "trials.csv", "-r", "friend", "--params", "tolerance", "--grid", "64")
    fit += ("--bounds", "tolerance=0.5:0.6", "--bootstrap", "40", "--write", "mine")
    refused = run_cli(*fit, cwd=tmp_path)
    assert refused.returncode == 2, refused.stderr
    assert "--write mine: not written, as the data do not determine tolerance: its interval" in (
        refused.stderr
    )
    assert mine.read_text() == before
    forced = run_cli(*fit, "--force", "--json", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert json.loads(forced.stdout)["params"]["tolerance"]["determined"] is False
    assert mine.read_text() != before


def test_the_group_is_resampled_by_participant_when_the_trials_name_enough_of_them() -> None:
    """Every trial named, four participants or more: each sample draws participants, each
    with all their trials. Otherwise over trials, the method saying why."""
    from avoidctl.analysis.fit.certainty import group_sampling

    names = ["P1"] * 6 + ["P2", "P3", "P4", "P5"]
    sampling = group_sampling(names, 200, np.random.default_rng(0))
    assert sampling.method.startswith("bootstrap over participants (each with all their trials)")
    assert (sampling.trials, sampling.participants) == (10, 5)
    weights = sampling.weights
    assert (weights[:, :6] == weights[:, :1]).all(), "P1's trials are drawn together"
    assert ((weights[:, :6].mean(axis=1) + weights[:, 6:].sum(axis=1)) == 5).all()
    assert (weights[:, 0] == 0).any() and (weights[:, 0] >= 2).any()
    for given, why, participants in (
        (["P1", "P2", "P3"] * 3, "(3 participant(s), too few to resample: at least 4)", 3),
        (["P1", "", "P2", "P3", "P4"], "(not every trial names its participant)", 4),
        ([""] * 8, "(no participant ids)", None),
    ):
        over_trials = group_sampling(given, 200, np.random.default_rng(0))
        assert over_trials.method.startswith("bootstrap over trials, ")
        assert over_trials.method.endswith(why) and over_trials.participants == participants
        assert (over_trials.weights.sum(axis=1) == len(given)).all()
        assert len({tuple(row) for row in over_trials.weights[:, : len(given)]}) > 20


def test_keys_that_trade_off_are_said_and_not_determined_unless_pinned() -> None:
    """Picks along a valley (r near 1): a warning, and both keys not determined jointly;
    the same trade-off within narrow intervals is determined all the same; independent
    picks are neither."""
    from avoidctl.analysis.fit.certainty import Sampling, certainty

    axes = [
        Axis("tolerance", "friend.tolerance", 0.75, 0.5, 1.5),
        Axis("decay", "friend.decay", 0.7, 0.5, 0.9),
    ]
    rng = np.random.default_rng(1)
    along = rng.uniform(0.35, 0.65, 300)
    valley = np.column_stack([along, along + rng.normal(0, 0.02, 300)])
    sampling = Sampling("a bootstrap", np.ones((300, 12)), 12, 3)
    sure = certainty(axes, np.array([0.5, 0.5]), valley, sampling)
    [pair] = sure.correlations
    assert pair.keys == ("tolerance", "decay") and pair.r is not None and pair.r > 0.95
    assert pair.trade_off and "tolerance and decay trade off (r = +0.9" in (pair.warning() or "")
    assert {k: e.undetermined for k, e in sure.params.items()} == {
        "tolerance": f"it trades off with decay (r = {pair.r:+.2f}): not determined jointly",
        "decay": f"it trades off with tolerance (r = {pair.r:+.2f}): not determined jointly",
    }
    assert sure.params["tolerance"].as_json()["participants"] == 3
    narrow = certainty(axes, np.array([0.5, 0.5]), 0.5 + (valley - 0.5) / 10, sampling)
    assert narrow.correlations[0].trade_off
    assert [e.undetermined for e in narrow.params.values()] == [None, None]
    apart = certainty(axes, np.array([0.5, 0.5]), rng.uniform(0.4, 0.6, (300, 2)), sampling)
    assert not apart.correlations[0].trade_off and apart.correlations[0].warning() is None
    assert [e.undetermined for e in apart.params.values()] == [None, None]
    flat = certainty(axes, np.array([0.5, 0.5]), np.column_stack([along, 0 * along]), sampling)
    assert flat.correlations[0].r is None and not flat.correlations[0].trade_off


def test_tolerance_and_decay_of_alike_approaches_trade_off_and_are_not_written(
    tmp_path: Path,
) -> None:
    """Every hand held at about 30 cm, marked late by a reaction with noise: many
    (tolerance, decay) pairs cross the threshold at the same frame, so the two trade off.
    The fit reports both not determined, with intervals wide enough to hold the truth,
    and --write refuses them unless --force. Why depends on where the bootstrap's picks
    fall along the valley: spread over it, the two trade off (warned, r > 0.9); piled at
    a bound of decay, decay reaches the bound and tolerance, fitted beside it, holds only
    there."""
    truth = {"tolerance": 0.9, "decay": 0.75}
    trials = make_trials(
        tmp_path, 16, overrides_of(truth), seed=3, reaction_s=REACTION_S, scene=held
    )
    assert all(observed is not None for _, _, observed, _ in trials)
    write_table(tmp_path / "trials.csv", trials)
    mine = tmp_path / "personalities" / "mine.yaml"
    mine.parent.mkdir()
    shutil.copy(DEFAULT_PROFILE, mine)
    before = mine.read_text()
    fit = ("fit", "trials.csv", "-r", "friend", "--params", "tolerance,decay", "--grid", "1024")
    fit += ("--bootstrap", "100", "--reaction", repr(REACTION_S))  # a grid fine enough to
    # put points on the valley's floor, all as good as the best: the picks are drawn among them
    result = run_cli(*fit, "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    [pair] = out["correlations"]
    assert pair["keys"] == ["tolerance", "decay"]
    if pair["trade_off"]:
        assert f"tolerance and decay trade off (r = {pair['r']:+.2f} over the bootstrap)" in (
            result.stderr
        )
    reasons = ("it trades off with ", "reaches a bound of the search")
    for key in truth:
        found = out["params"][key]
        lo, hi = found["ci"]
        assert lo <= truth[key] <= hi, (key, found)
        assert not found["determined"] and any(r in found["why"] for r in reasons), found
    text = run_cli(*fit, "--write", "mine", cwd=tmp_path)
    assert text.returncode == 2 and mine.read_text() == before
    assert "--write mine: not written, as the data do not determine tolerance: " in text.stderr
    forced = run_cli(*fit, "--write", "mine", "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert "correlation of tolerance and decay: " in forced.stdout
    assert forced.stdout.count("not determined: ") == 2, forced.stdout
    assert mine.read_text() != before


def test_a_group_bootstrap_over_participants_counts_people_not_trials(tmp_path: Path) -> None:
    """One participant with most of the trials (30, tolerance 0.6), three with five each
    (1.1): resampled over trials, the first participant's trials outweigh the others in
    every sample and the interval is narrow; resampled over participants, the samples
    without them show how far the group's value rests on one person. The same trials
    without participant ids are resampled over trials, and the output says which."""
    many = make_trials(tmp_path, 30, ["friend.tolerance=0.6"], seed=21, participant="P1")
    few = [
        trial
        for i, name in enumerate(("P2", "P3", "P4"))
        for trial in make_trials(tmp_path, 5, ["friend.tolerance=1.1"], 30 + i, name)
    ]
    write_table(tmp_path / "people.csv", many + few)
    write_table(tmp_path / "trials.csv", [(*trial[:3], "") for trial in many + few])
    fit = ("--params", "tolerance", "-r", "friend", "--grid", "128", "--bootstrap", "200")
    people = run_cli("fit", "people.csv", *fit, "--json", cwd=tmp_path)
    trials = run_cli("fit", "trials.csv", *fit, "--json", cwd=tmp_path)
    assert people.returncode == 0 and trials.returncode == 0, people.stderr + trials.stderr
    by_people, by_trials = json.loads(people.stdout), json.loads(trials.stdout)
    assert by_people["interval"].startswith("bootstrap over participants (each with all their")
    assert by_trials["interval"].startswith("bootstrap over trials, ")
    p, t = by_people["params"]["tolerance"], by_trials["params"]["tolerance"]
    assert (p["trials"], p["participants"], t["trials"], t["participants"]) == (45, 4, 45, None)
    assert p["value"] == t["value"], "the estimate is the same: only its interval differs"
    assert p["ci"][1] - p["ci"][0] > 1.5 * (t["ci"][1] - t["ci"][0]), (p, t)
    assert p["ci"][1] > 1.0 > t["ci"][1], "the samples without P1 reach the others' value"
    text = run_cli("fit", "people.csv", *fit, cwd=tmp_path)
    assert "; 45 trial(s), 4 participant(s))" in text.stdout
    assert "intervals: bootstrap over participants (each with all their trials)" in text.stdout


@pytest.mark.parametrize("size", [1, 2, 9, 400])
def test_the_correlations_ranks_are_scipys_with_ties_averaged(size: int) -> None:
    """The rank correlation's ranks, made without importing scipy.stats, are its
    rankdata's: on distinct values and on values tied in runs of every length."""
    from scipy.stats import rankdata  # type: ignore[import-untyped]

    from avoidctl.analysis.fit.certainty import tied_ranks

    rng = np.random.default_rng(size)
    for values in (rng.random(size), rng.integers(0, 4, size).astype(float), np.zeros(size)):
        assert np.array_equal(tied_ranks(values), rankdata(values))
