"""A run log replays as it ran: the sidecar keeps the profile and motion files as the run
read them (and every hot reload), and replay rebuilds the pipeline from them, whatever
happened to the files since; a sidecar that is corrupt or belongs to another log is an
error, not a silent fallback."""

from __future__ import annotations

import contextlib
import json
import shutil
import subprocess
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest

from avoidctl.analysis.replay.stepping import replay, trace
from avoidctl.config.pipeline import Pipeline, Sources, load, setup_from_sources
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.records.distance_log import read_distance_log
from avoidctl.step.names import Dominance, RelationshipName
from conftest import DEFAULT_PROFILE, EXAMPLES, REPO, pipeline, run_cli, step_one
from harness import finish, hand_at, rows, start_run, wait_rows

TARGETS = tuple(f"target_j{j}" for j in range(1, 7))
COMPARED = ("n", "s", "phase", "motion", "intensity", "event", *TARGETS, "speed")
TOLERANCE = "    tolerance: 0.75 "
STRIKE_OUT = "joints: [0, -40, 30, 45, 0, 0]"


def assert_same_frames(log: Path, replayed: Path) -> None:
    ran, again = rows(log), rows(replayed)
    assert len(ran) == len(again) > 0
    for a, b in zip(ran, again, strict=True):
        for column in COMPARED:
            assert a[column] == b[column], (a["frame"], column, a[column], b[column])


def differs(log: Path, replayed: Path) -> bool:
    return any(
        a[column] != b[column]
        for a, b in zip(rows(log), rows(replayed), strict=True)
        for column in COMPARED
    )


def study_folder(folder: Path) -> Path:
    """A study folder as a run sees it: its own profile (a copy of the default) and its
    own motions, found by name from the run's working folder."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copytree(REPO / "motions", folder / "motions")
    profile = folder / "mine.yaml"
    profile.write_text(DEFAULT_PROFILE.read_text())
    return profile


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """One run (a friend's hand at 30 cm, 6 s, a noisy sensor) in a study folder; the
    tests copy its log and sidecar and change what they need."""
    folder = tmp_path_factory.mktemp("study")
    profile = study_folder(folder)
    log = folder / "run.csv"
    with (
        VirtualArduino(hand_at(30.0), noise=True) as sensor,
        VirtualMyCobot(angles=[0.0, -10.0, -50.0, -30.0, 0.0, 0.0]) as arm,
    ):
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), "--duration", "6")
        code, _out, err = finish(proc)
    assert code == 0, err
    assert any(r["event"] == "avoid" and r["motion"] == "strike" for r in rows(log))
    yield log


def copy_run(log: Path, folder: Path) -> Path:
    """The run's study folder copied whole (log, sidecar, profile, motions) to ``folder``;
    the sidecar's paths still name the original files, so the copy's are edited freely."""
    shutil.copytree(log.parent, folder, ignore=shutil.ignore_patterns("config"))
    return folder / log.name


def replay_to(
    log: Path, *args: str, cwd: Path | None = None, name: str = "replayed.csv"
) -> tuple[Path, str]:
    out = log.with_name(name)
    out.unlink(missing_ok=True)
    result = run_cli("replay", str(log), "--out", str(out), *args, cwd=cwd or log.parent)
    assert result.returncode == 0, result.stderr
    return out, result.stderr


def sidecar_of(log: Path) -> dict:
    return json.loads(log.with_suffix(".run.json").read_text())


def test_the_sidecar_stores_the_files_as_run(recorded: Path) -> None:
    side = sidecar_of(recorded)
    source = side["source"]
    assert source["profile"]["path"] == str(recorded.parent / "mine.yaml")
    assert source["profile"]["text"] == DEFAULT_PROFILE.read_text()
    table_i = {name for pair in side["profile"]["motions"].values() for name in pair.values()}
    assert set(source["motions"]) == table_i  # the six of Table I (no masked one: it is off)
    strike = source["motions"]["strike"]
    assert strike["path"] == str(recorded.parent / "motions" / "strike.yaml")
    assert strike["text"] == (REPO / "motions" / "strike.yaml").read_text()


def test_replay_reproduces_the_run_whatever_happened_to_its_files(
    recorded: Path, tmp_path: Path
) -> None:
    """The files edited (a warning, once), then deleted: every frame as it ran, from the
    run's own folder, where the edited files would be found by name."""
    log = recorded
    profile, strike = log.parent / "mine.yaml", log.parent / "motions" / "strike.yaml"
    saved = {path: path.read_text() for path in (profile, strike)}
    try:
        out, err = replay_to(log)
        assert_same_frames(log, out)
        assert err == ""  # nothing changed: nothing to say

        profile.write_text(saved[profile].replace(TOLERANCE, "    tolerance: 2.9  ", 1))
        out, err = replay_to(log)
        assert_same_frames(log, out)
        assert len(err.splitlines()) == 1 and "warning" in err and str(profile) in err

        strike.write_text(saved[strike].replace(STRIKE_OUT, "joints: [0, -30, 30, 45, 0, 0]"))
        out, err = replay_to(log)
        assert_same_frames(log, out)
        assert len(err.splitlines()) == 1 and str(profile) in err and "strike.yaml" in err

        profile.unlink()
        strike.unlink()
        out, err = replay_to(log)
        assert_same_frames(log, out)
        assert "Traceback" not in err
        # and moved away from its folder, replayed from elsewhere
        moved = copy_run(log, tmp_path / "elsewhere")
        shutil.rmtree(moved.parent / "motions")
        out, _err = replay_to(moved, cwd=tmp_path)
        assert_same_frames(log, out)
    finally:
        for path, text in saved.items():
            path.write_text(text)


def test_profile_and_set_on_the_command_line_replay_under_other_settings(
    recorded: Path, tmp_path: Path
) -> None:
    """--set: the run's profile as it ran (not as it is now) with that value; --profile:
    another profile; the run's relationship and Dominance hold for any not given."""
    log = recorded
    profile = log.parent / "mine.yaml"
    saved = profile.read_text()
    pristine = tmp_path / "pristine.yaml"
    pristine.write_text(saved)
    other = tmp_path / "other.yaml"
    other.write_text(saved.replace(TOLERANCE, "    tolerance: 2.9  ", 1))
    try:
        profile.write_text(saved.replace("decay: 0.7 ", "decay: 0.5 ", 1))  # since the run
        out, _ = replay_to(log, "--set", "friend.tolerance=0.5")
        assert differs(log, out) and "strike" in {r["motion"] for r in rows(out)}
        expected, _ = replay_to(
            log, "--profile", str(pristine), "-r", "friend", "-d", "high",
            "--set", "friend.tolerance=0.5", name="expected.csv",
        )  # fmt: skip
        assert rows(out) == rows(expected)
        out, _ = replay_to(log, "--profile", str(other))
        assert differs(log, out)
        assert "avoidance" not in {r["phase"] for r in rows(out)}
        assert "jitter" in {r["motion"] for r in rows(out)}  # high's endurance, as run
    finally:
        profile.write_text(saved)


def broken(log: Path, edit: object) -> Path:
    sidecar = log.with_suffix(".run.json")
    if callable(edit):
        side = json.loads(sidecar.read_text())
        edit(side)
        sidecar.write_text(json.dumps(side))
    else:
        assert isinstance(edit, str)
        sidecar.write_text(edit)
    return sidecar


def _wrong_type(side: dict) -> None:
    side["overrides"] = "friend.tolerance=2.9"


def _text_not_a_string(side: dict) -> None:
    side["source"]["profile"]["text"] = 7


def _no_source(side: dict) -> None:
    del side["source"]


def _other_frame_count(side: dict) -> None:
    side["frames"] = side["frames"] + 5


def _invalid_stored_profile(side: dict) -> None:
    text = side["source"]["profile"]["text"]
    side["source"]["profile"]["text"] = text.replace(TOLERANCE, "    tolerance: -1   ", 1)


def _motion_missing(side: dict) -> None:
    del side["source"]["motions"]["strike"]


@pytest.mark.parametrize(
    ("edit", "said"),
    [
        ("truncated", "not valid JSON"),
        (_wrong_type, "overrides"),
        (_text_not_a_string, "source.profile.text"),
        (_no_source, "source"),
        (_other_frame_count, "frames"),
        (_invalid_stored_profile, "tolerance"),
        (_motion_missing, "strike"),
    ],
)
def test_a_corrupt_or_mismatched_sidecar_is_an_error(
    recorded: Path, tmp_path: Path, edit: object, said: str
) -> None:
    log = copy_run(recorded, tmp_path / "run")
    if edit == "truncated":
        text = log.with_suffix(".run.json").read_text().rstrip()
        edit = text[: len(text) // 2]
    sidecar = broken(log, edit)
    result = run_cli("replay", str(log), "--json", cwd=log.parent)
    assert result.returncode == 2, result.stdout
    assert str(sidecar) in result.stderr and said in result.stderr
    assert "Traceback" not in result.stderr
    assert "--ignore-sidecar" in result.stderr
    # going on without it: today's replay of a log with no sidecar
    result = run_cli("replay", str(log), "--json", "--ignore-sidecar", "-r", "friend", "-d", "high")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frames"] == len(rows(log))


def test_a_run_renamed_with_its_sidecar_replays_and_another_logs_does_not(
    recorded: Path, tmp_path: Path
) -> None:
    """A log and its sidecar moved together into a study's folder under a new name still
    replay as the run ran; that sidecar beside another log (fewer frames) is an error."""
    log = copy_run(recorded, tmp_path / "run")
    moved = tmp_path / "study" / "p01.csv"
    moved.parent.mkdir()
    log.rename(moved)
    log.with_suffix(".run.json").rename(moved.with_suffix(".run.json"))
    result = run_cli("replay", str(moved), "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frames"] == len(rows(moved))
    short = moved.with_name("p02.csv")
    short.write_text("".join(moved.read_text().splitlines(keepends=True)[:-5]))
    shutil.copy(moved.with_suffix(".run.json"), short.with_suffix(".run.json"))
    result = run_cli("replay", str(short), cwd=tmp_path)
    assert result.returncode == 2
    assert "p02.run.json" in result.stderr and "frames" in result.stderr
    assert run_cli("replay", str(short), "--ignore-sidecar").returncode == 0


@contextlib.contextmanager
def reloading_run(folder: Path, *args: str) -> Iterator[tuple[subprocess.Popen[str], Path, Path]]:
    """A run in a study folder (a friend's hand at 30 cm) whose profile is edited at its
    tenth frame (tolerance 2.9: taken in when the strike under way ends)."""
    profile = study_folder(folder)
    text = profile.read_text()
    log = folder / "run.csv"
    with (
        VirtualArduino(hand_at(30.0)) as sensor,
        VirtualMyCobot(angles=[0.0, -10.0, -50.0, -30.0, 0.0, 0.0]) as arm,
    ):
        proc = start_run(sensor.path, arm.path, log, "--profile", str(profile), *args)
        wait_rows(log, 10)
        profile.write_text(text.replace(TOLERANCE, "    tolerance: 2.9  ", 1))
        yield proc, log, profile


def test_a_hot_reload_replays_at_its_frame(tmp_path: Path) -> None:
    """The profile edited mid-run: the replay switches to the reloaded profile after the
    very frame the run did, carrying the step's state, so every frame is the run's."""
    with reloading_run(tmp_path, "--duration", "8") as (proc, log, profile):
        code, _out, err = finish(proc)
    assert code == 0, err
    # the file is as the reload read it: nothing to warn of
    out, err = replay_to(log)
    assert_same_frames(log, out)
    assert err == ""
    side = sidecar_of(log)
    (reload,) = side["reloads"]
    assert "tolerance: 2.9" in reload["source"]["profile"]["text"]
    assert set(reload["source"]["motions"]) == set(side["source"]["motions"])
    frames = rows(log)
    at = reload["frame"]
    assert at < len(frames) - 5 and frames[at - 1]["phase"] == "avoidance"
    assert any(r["event"] == "avoid" for r in frames[:at])
    assert all(r["phase"] != "avoidance" for r in frames[at:])
    profile.write_text("name: gone\n")  # neither the edit nor the original is there now
    out, err = replay_to(log)
    assert_same_frames(log, out)
    assert len(err.splitlines()) == 1 and "warning" in err and str(profile) in err
    # so does --plot, which replays through trace()
    figure = tmp_path / "fig.svg"
    result = run_cli("replay", str(log), "--plot", str(figure), "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["avoid_count"] == sum(r["event"] == "avoid" for r in frames)


def test_a_killed_run_keeps_its_reloads(tmp_path: Path) -> None:
    """kill -9 after a hot reload: the sidecar already holds the reload (it is written
    when the reload is applied), so the log still replays as it ran, with a warning that
    the sidecar has no end."""
    with reloading_run(tmp_path) as (proc, log, _profile):
        deadline = time.monotonic() + 20
        while not sidecar_of(log).get("reloads"):
            assert time.monotonic() < deadline, "the reload never reached the sidecar"
            time.sleep(0.05)
        at = sidecar_of(log)["reloads"][0]["frame"]
        wait_rows(log, at + 10)
        proc.kill()
        proc.wait(timeout=10)
    assert "ended_at" not in sidecar_of(log)
    out, err = replay_to(log)
    assert_same_frames(log, out)
    assert "never finished" in err and "reloads" in err


def test_a_stored_setup_rebuilds_the_same_pipeline(tmp_path: Path) -> None:
    """The record of a setup rebuilds it through the same parse and validation, reading
    no file: the step's parameters and the motions are the same."""
    setup = load(str(DEFAULT_PROFILE), ["decay=0.6"])
    record = json.loads(json.dumps(setup.sources()))
    rebuilt = setup_from_sources(
        Sources.model_validate_json(json.dumps(record)), ["decay=0.6"], "run.json"
    )
    assert rebuilt.loaded.profile == setup.loaded.profile
    assert {k: m.motion for k, m in rebuilt.motions.items()} == {
        k: m.motion for k, m in setup.motions.items()
    }
    rel, dom = RelationshipName.friend, Dominance.high
    a, b = Pipeline.build(setup, rel, dom), Pipeline.build(rebuilt, rel, dom)
    assert replace(a.params, avoidance_frames=None) == replace(b.params, avoidance_frames=None)
    distance_log = read_distance_log(EXAMPLES / "friend_hand_stays.csv")
    assert replay(a, distance_log).as_json() == replay(b, distance_log).as_json()


@pytest.mark.parametrize("switch_at", [1, 7, 40, 64, 85])
def test_replay_switches_pipeline_after_the_frame_as_the_live_loop(
    switch_at: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """replay(switches=[(N, new)]) gives the frames of stepping one frame at a time and
    swapping the pipeline after frame N, as the live loop does, inside a block as at its
    edge; trace() too."""
    import avoidctl.analysis.replay.stepping as replay_module

    first = pipeline("friend", "high")
    second = pipeline("friend", "high", ["friend.tolerance=0.3", "robot.neutral_speed_pct=30"])
    readings: list[float | None] = [400.0] * 5 + [30.0] * 60 + [None, 20.0] * 10
    state = first.start()
    expected = []
    for i, raw in enumerate(readings):
        state, frame, command = step_one(first if i < switch_at else second, state, raw)
        expected.append((frame.frame, frame.s, frame.phase.value, command.speed))
    made = tmp_path / "made.csv"
    made.write_text("distance_cm\n" + "".join(f"{'none' if r is None else r}\n" for r in readings))
    distance_log = read_distance_log(made)
    monkeypatch.setattr(replay_module, "BLOCK_FRAMES", 16)  # blocks end at 16, 32, 48, 64
    out = tmp_path / "frames.csv"
    replay(first, distance_log, out, switches=[(switch_at, second)])
    got = [(int(r["frame"]), float(r["s"]), r["phase"], int(r["speed"])) for r in rows(out)]
    assert got == expected
    _, figure = trace(first, distance_log, "x", switches=[(switch_at, second)])
    assert figure.s == [e[1] for e in expected]


@pytest.mark.parametrize(
    "calibration", ['{"scale": 0, "offset_cm": 0}', '{"scale": NaN, "offset_cm": 0}']
)
def test_a_sidecar_with_a_calibration_no_file_could_hold_is_an_error(
    recorded: Path, tmp_path: Path, calibration: str
) -> None:
    log = copy_run(recorded, tmp_path / "run")
    side = log.with_suffix(".run.json")
    data = json.loads(side.read_text())
    data["calibration"] = "@"
    side.write_text(json.dumps(data).replace('"@"', calibration))
    result = run_cli("replay", str(log), cwd=tmp_path)
    assert result.returncode == 2, result.stdout
    assert "run.json: calibration.scale" in result.stderr and "Traceback" not in result.stderr


def test_set_on_replay_adds_to_the_runs_own_set_values(recorded: Path, tmp_path: Path) -> None:
    """The run ran with --set decay=0.8: a replay asking "and if e_th were 0.9" keeps it."""
    log = copy_run(recorded, tmp_path / "run")
    side = log.with_suffix(".run.json")
    data = json.loads(side.read_text())
    data["overrides"] = ["decay=0.8"]
    side.write_text(json.dumps(data))
    result = run_cli("replay", str(log), "--set", "friend.tolerance=0.9", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "e_th 0.9" in result.stdout and "c 0.8" in result.stdout


def test_another_runs_sidecar_by_name_is_said(recorded: Path, tmp_path: Path) -> None:
    """Same frame count, another log's name inside: replay goes on, and says so."""
    log = copy_run(recorded, tmp_path / "run")
    side = log.with_suffix(".run.json")
    data = json.loads(side.read_text())
    data["log"] = "runs/someone-else.csv"
    side.write_text(json.dumps(data))
    result = run_cli("replay", str(log), "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "written for someone-else.csv, not run.csv" in result.stderr
