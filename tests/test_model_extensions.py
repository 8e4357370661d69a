"""The model's extensions past the paper's equations (issue 14, items 6 and 7): the
approach-speed term of n and the choice of what an avoidance does to s. Without them a
profile's frames are the paper's, exactly as before they existed."""

from __future__ import annotations

import csv
import itertools
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from avoidctl.records.frame_log import ADDED_COLUMNS
from avoidctl.step.model import Frames, Params, State, advance
from conftest import DEFAULT_PROFILE, EXAMPLES, REPO, params, run_cli

# The commit before these keys existed: its frames are what "today" means.
BEFORE = "08d21b27b71ce61767f22ccbb27324ef7e08b6f6"
MODEL_COLUMNS = ("frame", "time_s", "distance_raw_cm", "distance_cm", "n", "s")
MODEL_COLUMNS += ("phase", "motion", "intensity", "event")

# the friend's curve pinned here, so that these tests do not follow edits of the profile
FRIEND = ["friend.a=0.5", "friend.b=-0.023", "friend.tolerance=0.75", "friend.max_dislike=3"]
FRIEND += ["friend.personal_space_cm=76", "decay=0.7"]
DISCHARGE = "after_avoidance={mode: discharge, factor: 0.3}"


def frames_of(p: Params, readings: list[float | None]) -> Frames:
    return advance(p, State(), readings)[1]


REPLAY_ALL = """
import json, sys
from pathlib import Path
try:
    from avoidctl.records.distance_log import read_distance_log
    from avoidctl.analysis.replay.stepping import replay
except ModuleNotFoundError:  # the commit's layout, before records/ and analysis/replay/
    from avoidctl.analysis.distance_log import read_distance_log
    from avoidctl.analysis.replay import replay
from avoidctl.config.pipeline import Pipeline, load
from avoidctl.step.names import Dominance, RelationshipName
setup, out = load(sys.argv[1]), Path(sys.argv[2])
for log in map(Path, sys.argv[3:]):
    for r in RelationshipName:
        for d in Dominance:
            name = f"{log.stem}.{r.value}.{d.value}"
            pipe = Pipeline.build(setup, r, d)
            summary = replay(pipe, read_distance_log(log), out / f"{name}.csv")
            (out / f"{name}.json").write_text(json.dumps(summary.as_json()))
"""


def test_without_the_new_keys_the_frames_are_those_of_the_commit_before_them(
    tmp_path: Path,
) -> None:
    """Both examples under every relationship and Dominance, with the profile and motions
    of that commit, replayed by its code and by this one: every cell of the model's
    columns and every figure of the summary the same, byte for byte; the frame log has the
    columns added since at the end, and the summary the felt and masked figures. (The arm
    targets are the animator's, which may change on its own; the model's frames are what
    it is given.)"""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs the git checkout")
    base = tmp_path / "base"
    base.mkdir()
    archive = subprocess.run(
        ["git", "-C", str(REPO), "archive", BEFORE, "avoidctl", "personalities", "motions"],
        capture_output=True,
    )
    if archive.returncode != 0:
        pytest.skip(f"commit {BEFORE[:7]} is not in this checkout")
    subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
    here = tmp_path / "cwd"  # the commit's motions in ./motions; no package of either
    here.mkdir()
    shutil.copytree(base / "motions", here / "motions")
    logs = [str(p) for p in sorted(EXAMPLES.glob("*.csv"))]
    outs = {}
    for name, path in (("before", str(base)), ("now", str(REPO))):
        outs[name] = tmp_path / name
        outs[name].mkdir()
        profile = str(base / "personalities" / "default.yaml")
        script = [sys.executable, "-c", REPLAY_ALL, profile, str(outs[name]), *logs]
        env = {"PYTHONPATH": path, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "no-config")}
        done = subprocess.run(script, cwd=here, env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in outs["before"].iterdir())
    assert len(names) == 2 * 12 * 2
    for name in names:
        before, now = (outs[k] / name for k in ("before", "now"))
        if name.endswith(".json"):
            old_json, new_json = json.loads(before.read_text()), json.loads(now.read_text())
            assert new_json["phase_share"].pop("masked") == 0.0, name  # added since
            added = {k: new_json.pop(k) for k in set(new_json) - set(old_json)}
            assert new_json == old_json, name  # every figure there was, the very same
            assert added == {  # nobody watching: what was felt is what was shown
                "felt_avoid_count": old_json["avoid_count"],
                "felt_first_avoid_frame": old_json["first_avoid_frame"],
                "felt_first_avoid_time_s": old_json["first_avoid_time_s"],
                "felt_avoidances": old_json["avoidances"],
                "masked_count": 0,
                "masked_avoidances": [],
                "end_strain": 0.0,
            }, name
            continue
        with before.open(newline="") as a, now.open(newline="") as b:
            old, new = list(csv.reader(a)), list(csv.reader(b))
        assert new[0] == [*old[0], *ADDED_COLUMNS]
        assert len(new) == len(old) > 80
        columns = [old[0].index(c) for c in MODEL_COLUMNS]
        for row_old, row_new in zip(old[1:], new[1:], strict=True):
            assert [row_new[i] for i in columns] == [row_old[i] for i in columns], name
            assert len(row_new) == len(row_old) + len(ADDED_COLUMNS)


def test_the_new_keys_at_their_defaults_change_nothing() -> None:
    log = read_log(EXAMPLES / "approach_retreat_glitches.csv")
    for rel in ("stranger", "acquaintance", "friend", "partner"):
        plain = frames_of(params(rel), log)
        given = [f"{rel}.approach_gain=0", f"{rel}.approach_ref_cm_s=100"]
        given += ["approach_max_cm_s=300", "after_avoidance={mode: refire}"]
        spelled = frames_of(params(rel, overrides=given), log)
        for column in ("distance_cm", "n", "s", "phase", "intensity", "fired", "approach_cm_s"):
            assert np.array_equal(getattr(plain, column), getattr(spelled, column)), column


def read_log(path: Path) -> list[float | None]:
    from avoidctl.records.distance_log import read_distance_log

    return read_distance_log(path).readings


# ---- 6. the distance and its change -------------------------------------------------


def speeds(readings: list[float | None], overrides: list[str] | None = None) -> list[float]:
    return frames_of(params("friend", overrides=overrides), readings).approach_cm_s.tolist()


def test_the_approach_speed_is_how_fast_the_distance_falls() -> None:
    """cm/s at 10 fps; still or receding is 0, and so is the very first reading."""
    assert speeds([100.0, 90.0, 95.0, 95.0, 80.0, 79.5]) == [0.0, 100.0, 0.0, 0.0, 150.0, 5.0]


def test_after_missing_readings_the_speed_is_over_the_time_since_the_last_one() -> None:
    """A frame without a reading has no speed (nothing was measured; n holds the last
    distance); the next reading is measured from the last one, over the frames between:
    here 30 cm in 0.3 s. Whether the hold had run out by then does not matter."""
    assert speeds([100.0, None, None, 70.0]) == [0.0, 0.0, 0.0, 100.0]
    long_gap = [100.0, *[None] * 9, 70.0]
    assert speeds(long_gap) == [0.0] * 10 + [30.0]
    assert frames_of(params("friend"), long_gap).distance_cm[9] == 700.0  # nobody, for n
    assert speeds([None, None, 30.0, 20.0]) == [0.0, 0.0, 0.0, 100.0]  # nothing before 30


def test_the_speed_is_of_the_filtered_distances_and_what_is_the_sensors_is_none() -> None:
    """From the distances n uses (calibrated, clamped, median-filtered); faster than
    approach_max_cm_s is the sensor, not a hand: a 3312 cm spike reads as 700 cm, and
    back to 30 cm is 6700 cm/s, no approach at all; so is a 0 cm glitch."""
    assert speeds([3312.0, 30.0]) == [0.0, 0.0]
    assert speeds([400.0, 320.0], ["approach_max_cm_s=1000"]) == [0.0, 800.0]
    assert speeds([60.0, 30.0, 20.0], ["approach_max_cm_s=300"]) == [0.0, 300.0, 100.0]
    assert speeds([60.0, 29.9], ["approach_max_cm_s=300"]) == [0.0, 0.0]  # 301 cm/s
    assert speeds([15.0, 0.5, 15.0, 14.0]) == [0.0, 0.0, 0.0, 10.0]  # 0.5: touching, 0 cm
    median = ["median_window=3"]
    assert speeds([40.0, 40.0, 0.0, 40.0, 30.0], median) == [0.0, 0.0, 0.0, 0.0, 100.0]


def test_glitches_set_off_no_avoidance_through_the_approach_speed(tmp_path: Path) -> None:
    """The shipped log with its spikes and 0 cm glitches, and the same log with each
    glitch replaced by the reading before it: under the approach term they avoid alike
    (the glitches counted as a hand at the cap gave a second avoidance)."""
    source = EXAMPLES / "approach_retreat_glitches.csv"
    rows = list(csv.reader(source.open()))
    glitches = [i for i, r in enumerate(rows[1:], 1) if not 2 <= float(r[1] or 100) <= 450]
    assert len(glitches) == 5
    for i in glitches:
        rows[i][1] = rows[i - 1][1]
    clean = tmp_path / "clean.csv"
    with clean.open("w", newline="") as out:
        csv.writer(out).writerows(rows)
    gain = ["-r", "friend", "--set", "friend.approach_gain=0.5", "--json"]
    figures = [json.loads(run_cli("replay", str(log), *gain).stdout) for log in (source, clean)]
    assert [f["avoidances"] for f in figures[:1]] == [figures[1]["avoidances"]]
    assert figures[0]["avoid_count"] == 1


def test_n_is_the_curve_times_one_plus_k_v_over_v_ref() -> None:
    p = params("friend", overrides=[*FRIEND, "friend.approach_gain=0.5"])
    f = frames_of(p, [60.0, 40.0, 40.0, 41.0, 100.0, 20.0])
    static = [p.a * math.exp(p.b * d) if d < 76 else 0.0 for d in f.distance_cm.tolist()]
    # 100 -> 20 cm in a frame is 800 cm/s: the sensor's, no approach term
    assert f.approach_cm_s.tolist() == [0.0, 200.0, 0.0, 0.0, 0.0, 0.0]
    expected = [n * (1.0 + 0.5 * v / 100.0) for n, v in zip(static, f.approach_cm_s, strict=True)]
    assert f.n.tolist() == expected
    assert f.n[1] == static[1] * 2.0 and f.n[2] == static[2] and f.n[4] == 0.0
    assert f.n[5] == static[5] > 0


def test_a_hand_that_darts_in_feels_worse_than_one_that_drifts_in() -> None:
    """A hand held at 70 cm, then at 40 cm: in one frame, or at 5 cm/s. With the paper's
    n (k = 0) the dart arrives with less s, having spent less time close, and neither
    avoids (40 cm is beyond where this friend's s can pass e_th); with k = 1 the dart's
    n and s at 40 cm are far above the drift's and it alone sets off an avoidance."""
    dart = [70.0] * 30 + [40.0] * 100
    drift = [70.0] * 30 + [70.0 - 0.5 * i for i in range(1, 61)] + [40.0] * 100
    arrive = {"dart": 30, "drift": 89}  # the first frame at 40 cm
    for k in (0, 1):
        p = params("friend", overrides=[*FRIEND, f"friend.approach_gain={k}"])
        got = {name: frames_of(p, log) for name, log in (("dart", dart), ("drift", drift))}
        at = {name: (got[name].n[i], got[name].s[i]) for name, i in arrive.items()}
        fired = {name: int(got[name].fired.sum()) for name in got}
        if k == 0:
            assert at["dart"][0] == at["drift"][0] and at["dart"][1] < at["drift"][1]
            assert fired == {"dart": 0, "drift": 0}
        else:
            assert at["dart"][0] > 3 * at["drift"][0] and at["dart"][1] > 1.4 * at["drift"][1]
            assert fired == {"dart": 1, "drift": 0}
            assert got["dart"].fired[arrive["dart"]]


def test_the_largest_approach_settings_accepted_give_finite_frames() -> None:
    """Every bound at once, and a hand flickering between the far end and as fast as the
    speed may be, 1000 cm/s: n at most a * (1 + 10 * 1000 / 1), every frame finite."""
    sets = ["friend.a=1000000", "friend.b=-0.0001", "friend.tolerance=999999"]
    sets += ["friend.max_dislike=1000000", "decay=0.9999999999999999"]
    sets += ["friend.approach_gain=10", "friend.approach_ref_cm_s=1", "approach_max_cm_s=1000"]
    p = params("friend", overrides=sets)
    f = frames_of(p, [450.0, 350.0] * 2000)
    assert f.approach_cm_s.max() == 1000.0 and f.n.max() <= 1e6 * 10001
    for column in (f.n, f.s, f.intensity, f.approach_cm_s):
        assert np.isfinite(column).all()


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ("friend.approach_gain=11", "relationships.friend.approach_gain: Input should be less"),
        ("friend.approach_gain=-0.1", "relationships.friend.approach_gain: Input should be gre"),
        ("friend.approach_ref_cm_s=0", "relationships.friend.approach_ref_cm_s: Input should"),
        ("approach_max_cm_s=1e9", "approach_max_cm_s: Input should be less than or equal"),
        ("friend.approach_gain=.inf", "relationships.friend.approach_gain"),
    ],
)
def test_approach_settings_out_of_bounds_are_refused(setting: str, words: str) -> None:
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--set", setting)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"--set {setting}: {words}" in result.stderr, result.stderr


def test_set_approach_gain_from_the_command_line() -> None:
    import json

    log = str(EXAMPLES / "friend_hand_stays.csv")
    plain = json.loads(run_cli("replay", log, "--json").stdout)
    darting = run_cli("replay", log, "--json", "--set", "friend.approach_gain=0.5")
    assert darting.returncode == 0, darting.stderr
    faster = json.loads(darting.stdout)
    assert faster["first_avoid_frame"] < plain["first_avoid_frame"]
    assert faster["max_s"] > plain["max_s"]


# ---- 7. what an avoidance does to s -----------------------------------------------


def test_by_default_an_avoidance_fires_again_while_s_stays_above_e_th() -> None:
    p = params("friend", overrides=FRIEND)
    assert p.discharge == 1.0
    f = frames_of(p, [10.0] * 200)
    fires = np.flatnonzero(f.fired).tolist()
    assert len(fires) >= 4
    # each next one fires on the very frame the one before has played to its end
    for i, j in itertools.pairwise(fires):
        assert j == i + p.avoidance_frames(float(f.intensity[i]))


def test_a_discharge_multiplies_s_by_its_factor_on_the_frame_an_avoidance_fires() -> None:
    refire = params("friend", overrides=FRIEND)
    discharge = params("friend", overrides=[*FRIEND, DISCHARGE])
    assert discharge.discharge == 0.3
    log = [60.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0]
    kept, relieved = frames_of(refire, log), frames_of(discharge, log)
    i = int(np.flatnonzero(kept.fired)[0])
    assert np.flatnonzero(relieved.fired).tolist() == [i]
    assert relieved.s[:i].tolist() == kept.s[:i].tolist()  # the same up to the firing frame
    felt = relieved.n[i] + 0.7 * relieved.s[i - 1]
    assert kept.s[i] == felt and relieved.s[i] == felt * 0.3
    # the avoidance's intensity is what was felt, before the relief
    assert relieved.intensity[i] == kept.intensity[i] == min(felt / 3.0, 1.0)
    # and s goes on from the relieved value
    assert relieved.s[i + 1] == relieved.n[i + 1] + 0.7 * relieved.s[i]
    assert (relieved.s[i:] < kept.s[i:]).all()


def test_a_discharge_makes_avoidances_come_less_often() -> None:
    """A hand held for a minute at a distance where s only just passes e_th, for a robot
    whose dislike fades slowly (c = 0.98): relieved by each avoidance, it takes longer
    than the avoidance itself to pass e_th again, so fewer fire. (With c = 0.7, s has
    forgotten the discharge within a second, long before a 3-10 s avoidance ends, and a
    hand held still sets off as many as with refire.)"""
    slow = ["friend.a=0.5", "friend.b=-0.023", "friend.decay=0.98", "friend.tolerance=9"]
    slow += ["friend.max_dislike=13.5", "friend.personal_space_cm=76"]
    log: list[float | None] = [40.0] * 600
    counts = {}
    for name, extra in (
        ("refire", []),
        ("0.3", [DISCHARGE]),
        ("0", [DISCHARGE.replace("0.3", "0")]),
    ):
        f = frames_of(params("friend", "medium", [*slow, *extra]), log)
        counts[name] = int(f.fired.sum())
        assert f.fired.nonzero()[0][0] == 115  # the first comes when it always did
    assert counts["refire"] > 2 * counts["0.3"] and counts["0.3"] >= counts["0"] >= 1
    held = params("friend", "medium", FRIEND)
    relieved = params("friend", "medium", [*FRIEND, DISCHARGE])
    still = [10.0] * 300
    assert frames_of(held, still).fired.sum() == frames_of(relieved, still).fired.sum()


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("after_avoidance: {mode: discharge}\n", 0, "mode: discharge needs a factor in [0, 1)"),
        ("after_avoidance:\n  mode: discharge\n  factor: 1\n", 2, "factor: Input should be less"),
        ("after_avoidance: {mode: refire, factor: 0.3}\n", 0, "factor is for mode: discharge"),
        ("after_avoidance: {mode: once}\n", 0, "mode: Input should be 'refire' or 'discharge'"),
        ("after_avoidance: {factr: 0.3}\n", 0, "unknown key (did you mean 'factor'?)"),
    ],
)
def test_bad_after_avoidance_is_named_with_file_and_line(
    tmp_path: Path, text: str, line: int, words: str
) -> None:
    base = DEFAULT_PROFILE.read_text(encoding="utf-8")
    profile = tmp_path / "p.yaml"
    profile.write_text(base + text, encoding="utf-8")
    first = len(base.splitlines()) + 1
    result = run_cli("profiles", "validate", str(profile))
    assert result.returncode == 2, result.stdout
    assert f"{profile}:{first + line}: after_avoidance" in result.stderr, result.stderr
    assert words in result.stderr, result.stderr
