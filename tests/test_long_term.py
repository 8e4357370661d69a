"""Long-term endurance (issue 15, part 2): strain from repeated near-threshold dislike
lowers the tolerance, rest restores it, and ``run --person`` carries it between runs."""

from __future__ import annotations

import csv
import json
import signal
from pathlib import Path

import numpy as np

from avoidctl.devices.virtual.arduino import VirtualArduino
from conftest import pipeline, run_cli
from harness import finish, hand_at, rows, start_run, wait_rows

ON = ["long_term.enabled=true"]
NEAR_CM = 38.0  # a friend's s saturates at 0.69 there: 92 % of e_th (0.75), never past it
APPROACHES = ([NEAR_CM] * 60 + [400.0] * 30) * 5  # 6 s near, 3 s away, five times


def near_log(path: Path) -> Path:
    with path.open("w", newline="") as handle:
        out = csv.writer(handle, lineterminator="\n")
        out.writerow(["distance_cm"])
        out.writerows([d] for d in APPROACHES)
    return path


def test_repeated_near_threshold_approaches_set_off_an_avoidance_only_with_strain(
    tmp_path: Path,
) -> None:
    """The paper's model never avoids (s peaks below e_th at every approach); with
    long_term on the strain lowers e_th until an approach passes it."""
    log = str(near_log(tmp_path / "near.csv"))
    plain = run_cli("replay", log, "-r", "friend", "--json")
    assert plain.returncode == 0, plain.stderr
    paper = json.loads(plain.stdout)
    assert paper["avoid_count"] == 0 and 0.6 < paper["max_s"] < 0.75
    frames, figure = tmp_path / "frames.csv", tmp_path / "strain.png"
    strained = run_cli(
        "replay",
        log,
        "-r",
        "friend",
        "--set",
        ON[0],
        "--json",
        "--out",
        str(frames),
        "--plot",
        str(figure),
    )
    assert strained.returncode == 0, strained.stderr
    assert figure.read_bytes().startswith(b"\x89PNG")  # with its strain panel
    summary = json.loads(strained.stdout)
    assert summary["avoid_count"] >= 1 and summary["max_s"] == paper["max_s"]
    assert summary["avoidances"][0]["time_s"] > 9.0  # not in the first approach
    logged = rows(frames)
    first = summary["avoidances"][0]["frame"]
    at_fire = logged[first - 1]
    assert float(at_fire["s"]) > float(at_fire["tolerance_eff"]) and float(at_fire["s"]) < 0.75
    strain = [float(r["strain"]) for r in logged]
    assert max(strain) == strain[-31] > 0  # grows near the limit; not while away


def test_rest_restores_the_tolerance() -> None:
    """Strain halves every half-life: after a long rest e_th_eff is back at e_th."""
    pipe = pipeline("friend", overrides=[*ON, "long_term.half_life_s=60"])
    readings = [NEAR_CM] * 200 + [400.0] * 6000  # 20 s near, 10 min away
    _, frames, _ = pipe.advance(pipe.start(), readings)
    e_th = pipe.params.tolerance
    assert frames.tolerance_eff[199] < 0.9 * e_th
    rest = frames.strain[200:]
    assert (np.diff(rest) < 0).all()  # decaying all the way
    half = 200 + 600  # one half-life into the rest
    assert np.isclose(frames.strain[half - 1], frames.strain[199] / 2, rtol=1e-9)
    assert frames.tolerance_eff[-1] > 0.999 * e_th  # ten half-lives: a 1,024th of it left


def test_a_person_brings_their_strain_to_their_next_run(tmp_path: Path) -> None:
    """Two runs with the same --person: the second starts from the strain the first left
    (recorded in its sidecar), so it reaches the limit sooner; its log replays from that
    start to the run's frames, and `people` shows the person."""
    sets = ["-r", "friend", "--set", ON[0], "--set", "long_term.gain_per_s=0.05"]
    logs = []
    for k in (1, 2):
        log = tmp_path / f"run{k}.csv"
        with VirtualArduino(hand_at(NEAR_CM), noise=False) as sensor:  # no arm: not its test
            proc = start_run(sensor.path, "none", log, *sets, "--person", "P07", "--duration", "4")
            code, out, err = finish(proc)
        assert code == 0, err
        assert ("first run" if k == 1 else "starts from") in out  # the briefing says it
        logs.append(log)
    first, second = (_first_avoid(rows(log)) for log in logs)
    assert second < first
    side = [json.loads(log.with_suffix(".run.json").read_text()) for log in logs]
    assert side[0]["person"] == {"id": "P07", "start_strain": 0.0}
    assert side[1]["person"]["start_strain"] > 0.9 * side[0]["end_strain"] > 0
    again = tmp_path / "again.csv"
    assert run_cli("replay", str(logs[1]), "--out", str(again)).returncode == 0
    model = ["frame", "s", "phase", "event", "strain", "tolerance_eff"]
    assert [[r[c] for c in model] for r in rows(again)] == [
        [r[c] for c in model] for r in rows(logs[1])
    ]
    shown = run_cli("people", "show", "P07", "--json")
    assert shown.returncode == 0 and json.loads(shown.stdout)["runs"] == 2
    assert run_cli("people", "forget", "P07").returncode == 0
    assert run_cli("people", "show", "P07").returncode == 2


def test_person_needs_long_term_and_an_id_not_a_name(tmp_path: Path) -> None:
    log = str(tmp_path / "never.csv")
    off = run_cli("run", "--sim", "--no-live", "--duration", "1", "--person", "P1", "--log", log)
    assert off.returncode == 2 and "long_term off" in off.stderr and "--person" in off.stderr
    named = run_cli(
        "run", "--sim", "--no-live", "--person", "Ann Smith", "--set", ON[0], "--log", log
    )
    assert named.returncode == 2 and "not a person ID" in named.stderr
    assert not Path(log).exists()


def _first_avoid(logged: list[dict[str, str]]) -> int:
    return next(int(r["frame"]) for r in logged if r["event"] == "avoid")


def test_one_run_per_person_and_no_forget_during_it(tmp_path: Path) -> None:
    """A second run with a person already in a run, and `people forget` of them, are
    refused naming the run (the last to end overwrote the other's strain, and the run
    wrote back a forgotten record); the first run keeps its strain."""
    sets = ["-r", "friend", "--set", ON[0], "--person", "P11"]
    with VirtualArduino(hand_at(NEAR_CM), noise=False) as sensor:
        log = tmp_path / "first.csv"
        first = start_run(sensor.path, "none", log, *sets)  # until stopped: never over meanwhile
        wait_rows(log, 10)
        second = run_cli("run", "--sim", "--no-live", *sets, "--log", str(tmp_path / "2.csv"))
        forgot = run_cli("people", "forget", "P11")
        first.send_signal(signal.SIGINT)
        code, _out, err = finish(first)
    assert code == 130, err
    for refused in (second, forgot):
        assert refused.returncode == 2, refused.stderr
        assert f"P11 is in a run (PID {first.pid}, started " in refused.stderr
    assert not (tmp_path / "2.csv").exists()
    side = json.loads(log.with_suffix(".run.json").read_text())
    shown = json.loads(run_cli("people", "show", "P11", "--json").stdout)
    assert shown["runs"] == 1 and shown["strain_at_last_run"] == side["end_strain"] > 0
    assert run_cli("people", "forget", "P11").returncode == 0  # the run over: it may
