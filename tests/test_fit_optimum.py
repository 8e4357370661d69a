"""`avoidctl fit` finds its optimum: the predicted first avoidance is the threshold's
crossing placed inside its frame (worked out here by hand from the model's s), so the
loss is continuous and the search closes in on its minimum; the answer is never worse
than the truth, the grid's best point or a point the user names (``--check``); and a
grid over thousands of trials is scored without an array of trials x points."""

from __future__ import annotations

import json
import math
import random
import tracemalloc
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from test_fit import approach, overrides_of

from conftest import pipeline, run_cli

if TYPE_CHECKING:
    from avoidctl.analysis.fit.table import FitTask

REACTION_NOISE_S = 0.08


def first_avoidance_s(distances: list[float], overrides: list[str]) -> float | None:
    """The first avoidance worked out by hand: replay's first avoiding frame k (through
    Step.advance), and the moment inside it that s passed e_th, on the straight line from
    the frame before (frame k at k x 0.1 s; s_0 = 0 before the first)."""
    pipe = pipeline("friend", "medium", overrides)
    _, frames, _ = pipe.advance(pipe.start(), list(distances))
    fired = np.flatnonzero(frames.fired)
    if not len(fired):
        return None
    k, e_th = int(fired[0]), pipe.params.tolerance
    before = float(frames.s[k - 1]) if k else 0.0
    return (k + (e_th - before) / (float(frames.s[k]) - before)) / 10


def loss_by_hand(trials: list[tuple[list[float], float | None]], overrides: list[str]) -> float:
    """The mean over trials of the squared error, 3 s (the default penalty) for a miss."""
    total = 0.0
    for distances, observed in trials:
        predicted = first_avoidance_s(distances, overrides)
        if (predicted is None) != (observed is None):
            total += 3.0**2
        elif predicted is not None and observed is not None:
            total += (predicted - observed) ** 2
    return total / len(trials)


def people(
    folder: Path, count: int, truth: dict[str, float], seed: int
) -> list[tuple[list[float], float | None]]:
    """Trials of a person whose robot has ``truth``: each marked at the model's crossing
    plus a reaction's noise (seeded), written as distance logs and a trials table."""
    rng = random.Random(seed)
    rows, trials = [], []
    for i in range(count):
        distances = approach(rng)
        (folder / f"t{i:03d}.csv").write_text(
            "distance_cm\n" + "\n".join(map(repr, distances)) + "\n"
        )
        t = first_avoidance_s(distances, overrides_of(truth))
        observed = None if t is None else round(max(t + rng.gauss(0, REACTION_NOISE_S), 0), 4)
        trials.append((distances, observed))
        rows.append(f"t{i:03d}.csv,{'' if observed is None else observed}")
    (folder / "trials.csv").write_text("log,observed_avoid_s\n" + "\n".join(rows) + "\n")
    return trials


def test_the_crossing_is_interpolated_inside_its_frame_on_the_logs_own_clock(
    tmp_path: Path,
) -> None:
    """A hand held at 30 cm, frames at uneven times: with s_{k-1} <= e_th < s_k at frame
    k, t = t_{k-1} + (e_th - s_{k-1}) / (s_k - s_{k-1}) (t_k - t_{k-1}); crossed in the
    first frame, from s_0 = 0 one nominal frame (0.1 s) before it. Both the grid (the
    sweep) and the one point (the replay, through --check) predict it."""
    from avoidctl.analysis.fit.space import axes_of
    from avoidctl.analysis.fit.table import FitTask, grid_table
    from avoidctl.analysis.fit.trials import read_trials
    from avoidctl.analysis.sweep.workers import Workers
    from avoidctl.config.pipeline import load
    from avoidctl.step.names import RelationshipName

    times = [1.0, 1.13, 1.21, 1.36, 1.42, 1.55, 1.71, 1.80]
    (tmp_path / "held.csv").write_text("time_s,distance_cm\n" + "".join(f"{t},30\n" for t in times))
    (tmp_path / "trials.csv").write_text("log,observed_avoid_s\nheld.csv,1.3\n")
    p = pipeline("friend", "medium").params
    n = p.a * math.exp(p.b * 30.0)
    s = [0.0]
    for _ in times:
        s.append(n + p.decay * s[-1])
    e_th = (s[3] + s[4]) / 2  # crossed in frame 4: between 1.21 s and 1.36 s, halfway in s
    fraction = (e_th - s[3]) / (s[4] - s[3])
    expected = {e_th: 1.21 + fraction * 0.15, n / 2: 0.9 + 0.5 * 0.1}  # the first frame's
    for tolerance, t in expected.items():
        checked = run_cli(
            "fit", "trials.csv", "-r", "friend", "--params", "tolerance", "--grid", "27",
            "--bounds", "tolerance=0.1:2", "--check", f"tolerance={tolerance!r}", "--json",
            "--bootstrap", "20", cwd=tmp_path,
        )  # fmt: skip
        assert checked.returncode == 0, checked.stderr
        (check,) = json.loads(checked.stdout)["checks"]
        assert check["loss"] == pytest.approx((t - 1.3) ** 2, rel=1e-9), (tolerance, t)
    setup = load("default", [])
    rel = RelationshipName("friend")
    axes = axes_of(setup, ["tolerance"], {"tolerance": (0.1, 2.0)}, rel)
    task = FitTask(setup, rel, axes, read_trials(tmp_path / "trials.csv"), 3.0)
    units = np.array(sorted(axes[0].unit(v) for v in expected))
    swept = grid_table(task, [units], 1.0, lambda *_: lambda _: None, Workers())
    by_hand = [(expected[v] - 1.3) ** 2 for v in sorted(expected)]
    assert swept.totals.tolist() == pytest.approx(by_hand, rel=1e-9)
    assert swept.table.losses[:, 0].tolist() == pytest.approx(by_hand, rel=1e-6)  # float32


def test_the_answer_is_no_worse_than_the_truth_and_check_says_where_it_stands(
    tmp_path: Path,
) -> None:
    """Trials of known tolerance and decay with reaction noise: unaided, the fit's loss
    at its answer is no larger than at the true constants (scored by --check, and by
    hand); shown the truth it can only do better."""
    truth = {"tolerance": 1.1, "decay": 0.75}
    trials = people(tmp_path, 40, truth, seed=21)
    check = ",".join(f"{k}={v}" for k, v in truth.items())
    fit = ("fit", "trials.csv", "-r", "friend", "--params", "tolerance,decay", "--grid", "400")
    alone = run_cli(*fit, "--bootstrap", "50", "--json", cwd=tmp_path)
    assert alone.returncode == 0, alone.stderr
    found = json.loads(alone.stdout)
    result = run_cli(*fit, "--bootstrap", "50", "--check", check, "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    (at_truth,) = out["checks"]
    assert at_truth["params"] == pytest.approx(truth)
    assert at_truth["loss"] == pytest.approx(loss_by_hand(trials, overrides_of(truth)))
    assert found["loss"] <= at_truth["loss"], "unaided, the fit is no worse than the truth"
    assert at_truth["fit_loss"] == out["loss"] <= found["loss"], "a check only helps"
    values = {k: found["params"][k]["value"] for k in truth}
    assert found["loss"] == pytest.approx(loss_by_hand(trials, overrides_of(values)))


def test_the_answer_is_never_worse_than_any_point_of_its_grid(tmp_path: Path) -> None:
    """Every point of the fit's coarse grid (64 tolerances, as --grid 64 lays them),
    scored by hand: none is better than the answer."""
    trials = people(tmp_path, 30, {"tolerance": 0.9}, seed=5)
    result = run_cli(
        "fit", "trials.csv", "-r", "friend", "--params", "tolerance", "--grid", "64",
        "--bounds", "tolerance=0.5:2", "--bootstrap", "20", "--json", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    answer = json.loads(result.stdout)["params"]["tolerance"]["value"]
    at_answer = loss_by_hand(trials, [f"friend.tolerance={answer!r}"])
    grid = np.linspace(0.5, 2.0, 64)  # a linear axis: 2 / 0.5 is no more than 4
    best = min(loss_by_hand(trials, [f"friend.tolerance={v!r}"]) for v in grid.tolist())
    assert at_answer <= best + 1e-12, (answer, at_answer, best)


def test_a_check_better_than_the_grid_starts_a_search_and_a_bad_one_is_named(
    tmp_path: Path,
) -> None:
    """On a grid of 27 tolerances the truth lies between cells: its loss is below the
    grid's best, so a local search starts from it (said); a far point is only scored.
    A check that is not a point of --params is one line and exit 2."""
    people(tmp_path, 12, {"tolerance": 1.1}, seed=8)
    fit = ("fit", "trials.csv", "-r", "friend", "--params", "tolerance", "--grid", "27")
    fit += ("--bounds", "tolerance=0.3:2.5", "--bootstrap", "20")
    result = run_cli(*fit, "--check", "tolerance=1.1", "--check", "tolerance=2.5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    near, far = (line for line in result.stdout.splitlines() if "--check" in line)
    assert "better than the grid's best cell: a local search started from it" in near
    assert "searched" not in far
    as_json = run_cli(*fit, "--check", "tolerance=1.1", "--check", "tolerance=2.5", "--json",
                      cwd=tmp_path)  # fmt: skip
    out = json.loads(as_json.stdout)
    checks = out["checks"]
    assert [c["searched_from"] for c in checks] == [True, False]
    assert checks[0]["fit_loss"] == out["loss"] < checks[1]["loss"]
    assert f"  loss {out['loss']:.6g} s² a trial (squared error" in result.stdout
    for check, line in zip(checks, (near, far), strict=True):
        value = check["params"]["tolerance"]
        said = f"--check tolerance={value:.6g}: loss {check['loss']:.6g} (the fit's "
        assert line.startswith("  " + said + f"{out['loss']:.6g})"), line
    for bad, said in [
        ("decay=0.7", "--check decay=0.7: decay is not among --params (tolerance)"),
        ("tolerance=9", "--check tolerance=9: tolerance 9 is outside its bounds 0.3 to 2.5"),
        ("tolerance=x", "--check tolerance=x: expected KEY=V,KEY=V with numbers"),
    ]:
        refused = run_cli(*fit, "--check", bad, cwd=tmp_path)
        assert refused.returncode == 2 and said in refused.stderr, refused.stderr
        assert "Traceback" not in refused.stderr


def friend_task(folder: Path, trials: list[tuple[list[float], str]]) -> FitTask:
    """A fit of the default profile's friend tolerance and decay to ``trials`` (each a
    log's distances and its observed time), each log and the table written to ``folder``."""
    from avoidctl.analysis.fit.space import axes_of
    from avoidctl.analysis.fit.table import FitTask
    from avoidctl.analysis.fit.trials import read_trials
    from avoidctl.config.pipeline import load
    from avoidctl.step.names import RelationshipName

    rows = []
    for i, (distances, observed) in enumerate(trials):
        (folder / f"{i}.csv").write_text("distance_cm\n" + "\n".join(map(repr, distances)))
        rows.append(f"{i}.csv,{observed}")
    (folder / "trials.csv").write_text("log,observed_avoid_s\n" + "\n".join(rows) + "\n")
    setup = load("default", [])
    rel = RelationshipName("friend")
    axes = axes_of(setup, ["tolerance", "decay"], {}, rel)
    return FitTask(setup, rel, axes, read_trials(folder / "trials.csv"), 3.0)


@pytest.mark.parametrize("cells", [None, 1, 45])
def test_a_replay_of_the_trials_together_is_each_trial_replayed_alone(
    tmp_path: Path, cells: int | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The trials' s are computed together, a batch of logs of alike length at a time:
    whatever the batches (CROSSING_CELLS 1: a log each; 45: some of 2-40 frames; the
    default: all at once), each trial's predicted time is the crossing worked out by hand
    from its own replay, and never one that stays below the threshold or is empty."""
    from avoidctl.analysis.fit import replayer
    from avoidctl.analysis.fit.space import overrides

    if cells is not None:
        monkeypatch.setattr(replayer, "CROSSING_CELLS", cells)
    rng = random.Random(5)
    logs = [[20.0], [300.0] * 3, [60.0, 15.0, 15.0]]  # in frame 1; never; in frame 2
    for lo, hi in [(70.0, 400.0), (55.0, 80.0), (5.0, 300.0)] * 10:  # never, late, soon
        logs.append([round(rng.uniform(lo, hi), 1) for _ in range(rng.randint(2, 40))])
    task = friend_task(tmp_path, [(d, f"{len(d) / 10:.1f}") for d in logs])
    point = np.array([0.1, 0.7])
    got = replayer.Replayer(task).predicted(point).tolist()
    by_hand = [first_avoidance_s(d, overrides(task.axes, point)) for d in logs]
    assert by_hand[0] is not None and by_hand[1] is None and by_hand[2] is not None
    assert sum(t is None for t in by_hand) > 3 and sum(t is not None for t in by_hand) > 10
    for mine, hand in zip(got, by_hand, strict=True):
        assert math.isnan(mine) if hand is None else mine == pytest.approx(hand, abs=1e-12)


def test_a_grid_over_many_trials_holds_no_array_of_trials_by_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """150 trials of about a second each, a grid of 60 x 60 points, and the fit's memory
    bounds at 1 MB each (the losses kept, 32 MB by default; a chunk of trials'
    predictions, 8 MB), so that they bind as the defaults do over thousands of trials:
    scoring it holds less than one float64 array of trials x points would (the per-trial
    losses of its best points only, and one chunk of trials' predictions at a time), and
    its sums are those of the trials scored one by one at the grid's best point."""
    from avoidctl.analysis.fit import table as fit_table
    from avoidctl.analysis.fit.replayer import Replayer
    from avoidctl.analysis.sweep.workers import Workers

    monkeypatch.setattr(fit_table, "TABLE_BYTES", 2**20)
    monkeypatch.setattr(fit_table, "CHUNK_BYTES", 2**20)
    rng = random.Random(3)
    count, side = 150, 60
    trials = []
    for _ in range(count):
        near = rng.uniform(5, 30)
        distances = [120.0, 80.0, 50.0, *[round(near, 1)] * rng.randint(5, 9), 120.0]
        trials.append((distances, f"{rng.uniform(0.3, 0.9):.3f}"))
    task = friend_task(tmp_path, trials)
    units = [np.linspace(0, 1, side)] * 2
    tracemalloc.start()
    swept = fit_table.grid_table(task, units, 1 / (side - 1), lambda *_: lambda _: None, Workers())
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    points = side * side
    assert peak < points * count * 8, f"{peak / 2**20:.1f} MB"
    assert swept.table.losses.nbytes <= 2**20 / 2 < points * count * 4  # the best only
    kept = swept.table.points.tolist()
    best = swept.points[swept.lowest]
    assert len(kept) == 2**20 // (2 * 4 * count) < points and best.tolist() in kept
    assert swept.totals[swept.lowest] == pytest.approx(Replayer(task).loss(best), rel=1e-9)
