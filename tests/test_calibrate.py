"""`avoidctl calibrate` and `motions record`, driven with the virtual devices and
scripted input."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import pytest

from avoidctl.config.calibration import default_path
from avoidctl.devices.atom import RELEASE_ALL
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from conftest import DEFAULT_PROFILE, EXAMPLES, run_cli
from harness import NEUTRAL, finish, hand_at, rows, start_fresh, start_run

SCALE, OFFSET = 1.05, -2.0  # the virtual sensor reads raw = (true - OFFSET) / SCALE


def interactive(*args: str, cwd: Path) -> subprocess.Popen[str]:
    """The CLI as a process to talk to, in ``cwd``, with its config folder cwd/config."""
    return start_fresh(list(args), cwd, stdin=subprocess.PIPE)


def pose_calibration(
    cobot: VirtualMyCobot, profile: Path, cwd: Path, *extra: str
) -> subprocess.Popen[str]:
    """`calibrate pose` of ``profile`` with the arm ``cobot``, to talk to."""
    return interactive(
        "calibrate", "pose", "--arm", cobot.path, "--profile", str(profile), *extra, cwd=cwd
    )


def wait_for(proc: subprocess.Popen[str], words: str) -> str:
    assert proc.stdout is not None
    seen = ""
    while words not in seen:
        line = proc.stdout.readline()
        assert line, f"ended before {words!r}: {seen}"
        seen += line
    return seen


def say(proc: subprocess.Popen[str], text: str) -> None:
    assert proc.stdin is not None
    proc.stdin.write(text)
    proc.stdin.flush()


def copy_profile(tmp_path: Path) -> Path:
    path = tmp_path / "mine.yaml"
    path.write_text(DEFAULT_PROFILE.read_text())
    return path


def comments(text: str) -> list[str]:
    return [line.split("#", 1)[1] for line in text.splitlines() if "#" in line]


def test_sensor_calibration_recovers_a_known_scale_and_offset(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = tmp_path / "config"
    monkeypatch.setenv("AVOIDCTL_CONFIG_DIR", str(config))
    with VirtualArduino([None], noise=True) as sensor:
        proc = interactive(
            "calibrate",
            "sensor",
            "--sensor",
            sensor.path,
            "--samples",
            "20",
            "--json",
            cwd=tmp_path,
        )
        assert proc.stderr is not None
        for true in (10, 30, 60, 120):
            line = ""
            while "press Enter" not in line:
                line = proc.stderr.readline()
                assert line, "no prompt"
            assert f"{true} cm" in line
            sensor.hold((true - OFFSET) / SCALE)
            say(proc, "\n")
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    result = json.loads(out)
    assert set(result) == {"scale", "offset_cm", "residual_cm", "samples", "dropouts"}
    assert result["scale"] == pytest.approx(SCALE, abs=0.005)
    assert result["offset_cm"] == pytest.approx(OFFSET, abs=0.3)
    assert set(result["residual_cm"]) == {"10", "30", "60", "120"} and result["samples"] == 80
    saved = default_path(None, sensor.path)  # a pseudo-terminal has no serial number
    assert json.loads(saved.read_text())["scale"] == result["scale"]
    shown = run_cli("calibrate", "show", "--json", cwd=tmp_path)
    assert json.loads(shown.stdout)[0]["path"] == str(saved)


def test_fit_from_csv_ignores_zeros_spikes_and_dropouts(tmp_path: Path) -> None:
    pairs = tmp_path / "pairs.csv"
    lines = ["true_cm,raw_cm"]
    for true in (10.0, 40.0, 80.0):
        lines += [f"{true},{(true - OFFSET) / SCALE}"] * 8 + [
            f"{true},0",
            f"{true},3312",
            f"{true},",
        ]
    pairs.write_text("\n".join(lines) + "\n")
    out = tmp_path / "cal.json"
    result = run_cli("calibrate", "sensor", "--from-csv", str(pairs), "--json", "--out", str(out))
    assert result.returncode == 0, result.stderr
    fit = json.loads(result.stdout)
    assert fit["scale"] == pytest.approx(SCALE, rel=1e-9) and fit["offset_cm"] == pytest.approx(
        OFFSET, abs=1e-9
    )
    assert fit["dropouts"] == 3 and fit["samples"] == 33
    assert json.loads(out.read_text())["offset_cm"] == fit["offset_cm"]


def test_fit_refused_from_fewer_than_two_distances(tmp_path: Path) -> None:
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("true_cm,raw_cm\n10,9.9\n10,10.1\n30,0\n30,\n")
    result = run_cli(
        "calibrate", "sensor", "--from-csv", str(pairs), "--out", str(tmp_path / "c.json")
    )
    assert result.returncode == 2 and "two distances at least" in result.stderr
    assert not (tmp_path / "c.json").exists()


def test_run_applies_the_saved_calibration_and_replay_reproduces_it(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    saved = tmp_path / "config" / "calibration"
    saved.mkdir(parents=True)
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(20.0)) as sensor:
        saved /= default_path(None, sensor.path).name  # the sensor's own file, by port
        saved.write_text(json.dumps({"scale": 1.1, "offset_cm": 3.0}))
        code, _out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "2"))
    assert code == 0, err
    side = json.loads(log.with_suffix(".run.json").read_text())
    assert side["calibration"]["scale"] == 1.1 and side["calibration"]["offset_cm"] == 3.0
    last = rows(log)[-1]
    assert (last["distance_raw_cm"], last["distance_cm"]) == ("20.0", "25.0")
    replayed = tmp_path / "replayed.csv"
    assert run_cli("replay", str(log), "--out", str(replayed)).returncode == 0
    assert [r["s"] for r in rows(replayed)] == [r["s"] for r in rows(log)]


def test_replay_applies_a_calibration_file(tmp_path: Path) -> None:
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps({"scale": 1.0, "offset_cm": 500.0}))
    log = str(EXAMPLES / "friend_hand_stays.csv")
    assert json.loads(run_cli("replay", log, "--json").stdout)["avoid_count"] > 0
    forced = run_cli("replay", log, "--json", "--calibration", str(cal), "--force-calibration")
    moved = json.loads(forced.stdout)
    assert moved["avoid_count"] == 0 and moved["max_s"] == 0
    assert "offset_cm: +500 cm is more than 5 cm from 0" in forced.stderr


POSE = [10.0, -20.0, -40.0, -20.0, 5.0, 0.0]


def test_pose_calibration_writes_the_neutral_pose_keeping_comments(tmp_path: Path) -> None:
    profile = copy_profile(tmp_path)
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = pose_calibration(cobot, profile, tmp_path)
        say(proc, "yes\n")
        wait_for(proc, "neutral waiting pose")
        assert not cobot.state.servos_held
        cobot.state.angles = list(POSE)
        say(proc, "\n")
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert cobot.state.servos_held and "servos held again" in out
    text = profile.read_text()
    assert "neutral_deg: [10, -20, -40, -20, 5, 0]" in text
    assert comments(text) == comments(DEFAULT_PROFILE.read_text())
    shown = json.loads(run_cli("profiles", "show", str(profile), "--json").stdout)
    assert shown["robot"]["neutral_deg"] == POSE


def test_pose_outside_the_envelope_writes_nothing_and_holds(tmp_path: Path) -> None:
    profile = copy_profile(tmp_path)
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = pose_calibration(cobot, profile, tmp_path, "--yes")
        wait_for(proc, "neutral waiting pose")
        cobot.state.angles = [0.0, 0.0, 0.0, 0.0, 0.0, 175.0]
        say(proc, "\n")
        _out, err = proc.communicate(timeout=30)
        assert proc.returncode == 2 and "outside the envelope" in err and "J6 = 175" in err
        assert cobot.state.servos_held
    assert profile.read_text() == DEFAULT_PROFILE.read_text()


def test_no_confirmation_never_releases(tmp_path: Path) -> None:
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = pose_calibration(cobot, copy_profile(tmp_path), tmp_path)
        _out, err = proc.communicate("no\n", timeout=30)
        assert proc.returncode == 2 and "not released" in err
        assert RELEASE_ALL not in cobot.commands()


def test_recorded_motion_round_trips_through_validate_and_replay(tmp_path: Path) -> None:
    (tmp_path / "motions").mkdir()
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = interactive(
            "motions",
            "record",
            "swat",
            "--kind",
            "avoidance",
            "--arm",
            cobot.path,
            "--yes",
            cwd=tmp_path,
        )
        wait_for(proc, "Enter: keyframe")
        poses = [
            [0, -14, -50, -30, 0, 0],
            [0, -14, -50, -30, 0, 0],
            [-12, -16, -55, -25, 0, 0],
            [-20, -16, -55, -25, 0, 0],
        ]
        for pose in poses:
            cobot.state.angles = [float(x) for x in pose]
            time.sleep(0.6)
            say(proc, "\n")
            wait_for(proc, "keyframe")
        say(proc, "u\n")
        wait_for(proc, "3 keyframes")
        say(proc, "q\n")
        _out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert cobot.state.servos_held
    recorded = tmp_path / "motions" / "swat.yaml"
    assert run_cli("motions", "validate", str(recorded), cwd=tmp_path).returncode == 0
    shown = json.loads(run_cli("motions", "show", "swat", "--json", cwd=tmp_path).stdout)
    assert [k["joints"][0] for k in shown["keyframes"]] == [0, 0, 0, -12]
    profile = tmp_path / "swatter.yaml"
    profile.write_text(
        DEFAULT_PROFILE.read_text().replace("avoidance: strike}", "avoidance: swat}")
    )
    replayed = run_cli(
        "replay",
        str(EXAMPLES / "friend_hand_stays.csv"),
        "--profile",
        str(profile),
        "-d",
        "high",
        "--json",
        cwd=tmp_path,
    )
    assert replayed.returncode == 0, replayed.stderr
    assert json.loads(replayed.stdout)["avoidances"][0]["motion"] == "swat"


def test_curve_fit_reproduces_the_exact_a_and_b(tmp_path: Path) -> None:
    result = run_cli(
        "calibrate", "curve", "-r", "friend", "--point", "30:0.25", "--point", "10:0.4", "--json"
    )
    assert result.returncode == 0, result.stderr
    fit = json.loads(result.stdout)
    default = json.loads(run_cli("profiles", "show", "--json").stdout)["relationships"]["friend"]
    assert (fit["a"], fit["b"]) == (default["a"], default["b"])
    assert fit["frames_to_avoidance"]["30"] == 7 and fit["frames_to_avoidance"]["10"] == 3
    assert fit["frames_to_avoidance"]["100"] is None


def test_curve_write_keeps_every_comment(tmp_path: Path) -> None:
    profile = copy_profile(tmp_path)
    result = run_cli(
        "calibrate",
        "curve",
        "-r",
        "acquaintance",
        "--point",
        "20:0.7",
        "--point",
        "100:0.2",
        "--write",
        "--profile",
        str(profile),
    )
    assert result.returncode == 0, result.stderr
    text = profile.read_text()
    assert comments(text) == comments(DEFAULT_PROFILE.read_text())
    assert "{distance_cm: 20, n: 0.7}" in text
    shown = json.loads(run_cli("profiles", "show", str(profile), "--json").stdout)["relationships"]
    fit = json.loads(
        run_cli(
            "calibrate",
            "curve",
            "-r",
            "acquaintance",
            "--point",
            "20:0.7",
            "--point",
            "100:0.2",
            "--json",
        ).stdout
    )
    assert shown["acquaintance"]["a"] == pytest.approx(fit["a"], rel=1e-12)
    assert shown["acquaintance"]["b"] == pytest.approx(fit["b"], rel=1e-12)


@pytest.mark.parametrize(
    ("points", "words"),
    [
        (["30:0.25", "10:0.1"], "b < 0"),
        (["30:0.25"], "exactly twice"),
        (["30:x", "10:0.4"], "DISTANCE_CM:N"),
    ],
)
def test_impossible_curve_fits_exit_2(points: list[str], words: str) -> None:
    args = [arg for p in points for arg in ("--point", p)]
    result = run_cli("calibrate", "curve", "-r", "friend", *args)
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr


def test_writing_into_a_shipped_profile_is_refused(tmp_path: Path) -> None:
    result = run_cli(
        "calibrate",
        "curve",
        "-r",
        "friend",
        "--point",
        "30:0.25",
        "--point",
        "10:0.4",
        "--write",
        cwd=tmp_path,
    )
    assert result.returncode == 2 and "shipped with avoidctl" in result.stderr


def test_ctrl_c_while_recording_holds_the_servos_and_writes_nothing(tmp_path: Path) -> None:
    import signal

    (tmp_path / "motions").mkdir()
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = interactive(
            "motions",
            "record",
            "half",
            "--kind",
            "endurance",
            "--arm",
            cobot.path,
            "--yes",
            cwd=tmp_path,
        )
        wait_for(proc, "Enter: keyframe")
        say(proc, "\n")
        wait_for(proc, "keyframe 1")
        assert not cobot.state.servos_held
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
        assert proc.returncode == 130 and "servos are held" in err
        assert cobot.state.servos_held
    assert list((tmp_path / "motions").iterdir()) == []


def test_curve_from_a_hall_zone_uses_the_profiles_convention() -> None:
    by_zone = json.loads(
        run_cli("calibrate", "curve", "-r", "stranger", "--zone", "personal", "--json").stdout
    )
    by_points = json.loads(
        run_cli(
            "calibrate",
            "curve",
            "-r",
            "stranger",
            "--point",
            "46:0.8",
            "--point",
            "122:0.2",
            "--json",
        ).stdout
    )
    assert (by_zone["a"], by_zone["b"]) == (by_points["a"], by_points["b"])
    text = run_cli("calibrate", "curve", "-r", "stranger", "--zone", "personal")
    assert "a hand held at 100 cm: endured, never avoided" in text.stdout
    bad = run_cli("calibrate", "curve", "-r", "stranger", "--zone", "outer")
    assert bad.returncode == 2 and "intimate, personal, social, public" in bad.stderr
