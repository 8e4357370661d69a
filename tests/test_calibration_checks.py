"""A sensor calibration is checked before it is saved and whenever it is loaded, kept per
sensor, and announced when a run uses it (issue 12, point 5); the hand-guided arm is
held again whatever signal stops it. Real processes against the virtual devices."""

from __future__ import annotations

import io
import json
import signal
from pathlib import Path

import pytest
from test_calibrate import copy_profile, interactive, pose_calibration, say, wait_for

from avoidctl.config import calibration as cal
from avoidctl.config.pipeline import Pipeline
from avoidctl.devices.sensor import LineStats
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.live.briefing import briefing
from avoidctl.live.liveview import LiveView, Snapshot
from avoidctl.step.rate import FPS
from conftest import DEFAULT_PROFILE, EXAMPLES, pipeline, run_cli, step_one
from harness import NEUTRAL, finish, hand_at, rows, start_run

LOG = str(EXAMPLES / "friend_hand_stays.csv")


def pairs_csv(path: Path, raw_of: dict[float, float]) -> Path:
    """Recorded pairs, five readings at each true distance."""
    lines = ["true_cm,raw_cm"] + [f"{t},{r}" for t, r in raw_of.items() for _ in range(5)]
    path.write_text("\n".join(lines) + "\n")
    return path


# --- checked before it is saved ---------------------------------------------------------


@pytest.mark.parametrize(
    ("raw_of", "field", "figure"),
    [
        ({10: 5, 30: 15, 60: 30, 120: 60}, "scale", "distance = 2 * raw + 0 cm"),  # inches?
        ({10: 20, 30: 40, 60: 70, 120: 130}, "offset_cm", "distance = 1 * raw - 10 cm"),
        ({10: 10, 30: 36, 60: 60, 120: 120}, "residual_cm", "at 30 cm"),  # held at 36 cm
    ],
)
def test_an_implausible_fit_is_shown_and_not_saved(
    tmp_path: Path, raw_of: dict[float, float], field: str, figure: str
) -> None:
    pairs = pairs_csv(tmp_path / "pairs.csv", raw_of)
    out = tmp_path / "cal.json"
    result = run_cli("calibrate", "sensor", "--from-csv", str(pairs), "--out", str(out))
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"pairs.csv: {field}: " in result.stderr and "Traceback" not in result.stderr
    assert figure in result.stderr and "residuals" in result.stderr and "RMS" in result.stderr
    assert "--force" in result.stderr and not out.exists()
    forced = run_cli(
        "calibrate", "sensor", "--from-csv", str(pairs), "--out", str(out), "--force", "--json"
    )
    assert forced.returncode == 0, forced.stderr
    assert json.loads(out.read_text())["scale"] == json.loads(forced.stdout)["scale"]


def test_force_never_saves_a_scale_no_reader_would_load(tmp_path: Path) -> None:
    """Readings that fall as the object moves away fit a negative scale: shown, and not
    saved even with --force, since run and replay would refuse the file."""
    pairs = pairs_csv(tmp_path / "pairs.csv", {10: 50, 30: 30, 60: 2.5})
    out = tmp_path / "cal.json"
    for extra in ([], ["--force"]):
        result = run_cli("calibrate", "sensor", "--from-csv", str(pairs), "--out", str(out), *extra)
        assert result.returncode == 2, result.stdout + result.stderr
        assert "pairs.csv: scale: " in result.stderr and not out.exists()
        assert "--force" not in result.stderr  # no way around it is offered


def test_the_limits_are_those_the_help_states() -> None:
    lo, hi = cal.SCALE_RANGE
    shown = run_cli("calibrate", "sensor", "--help").stdout
    assert f"{lo:g}..{hi:g}" in shown and f"offset over {cal.MAX_OFFSET_CM:g} cm" in shown
    assert f"residual over {cal.MAX_RMS_RESIDUAL_CM:g} cm" in shown


# --- checked whenever it is loaded ------------------------------------------------------

BAD_FILES = [
    ('{"scale": NaN, "offset_cm": 0}', "scale"),
    ('{"scale": Infinity, "offset_cm": 0}', "scale"),
    ('{"scale": 0, "offset_cm": 0}', "scale"),
    ('{"scale": -1.05, "offset_cm": 2}', "scale"),
    ('{"scale": 1.0, "offset_cm": NaN}', "offset_cm"),
    ('{"scale": 1.0, "offset_cm": -Infinity}', "offset_cm"),
    ('{"scale": 1.0, "offset_cm": 1e999}', "offset_cm"),
    ('{"scale": "1.05", "offset_cm": 2}', "scale"),
    ('{"scale": true, "offset_cm": 2}', "scale"),
    ('{"scale": 1.0}', "offset_cm"),
    ('{"scale": 1.0, "offset_cm": 0, "samples": "many"}', "samples"),
    ('{"scale": 1.0, "offset_cm": 0, "residual_cm": {"10": NaN}}', "residual_cm.10"),
    ('{"scale": 1.0, "offset_cm": 0, "sensor": 12}', "sensor"),
]


@pytest.mark.parametrize(("text", "field"), BAD_FILES)
def test_a_hand_edited_calibration_is_refused_by_replay(
    tmp_path: Path, text: str, field: str
) -> None:
    path = tmp_path / "cal.json"
    path.write_text(text)
    result = run_cli("replay", LOG, "--calibration", str(path))
    assert result.returncode == 2, result.stdout
    assert f"{path}: {field}: " in result.stderr and "Traceback" not in result.stderr


def test_calibrate_show_names_a_bad_file_and_exits_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AVOIDCTL_CONFIG_DIR", str(tmp_path / "config"))
    good = tmp_path / "config" / "calibration" / "85736323.json"
    good.parent.mkdir(parents=True)
    good.write_text('{"scale": 1.02, "offset_cm": -1.5}')
    bad = good.with_name("port-dev-ttyUSB0.json")
    bad.write_text('{"scale": NaN, "offset_cm": 0}')
    result = run_cli("calibrate", "show", cwd=tmp_path)
    assert result.returncode == 2
    assert f"{bad}: scale: expected a positive finite number, got nan" in result.stderr
    assert f"{good}: distance = 1.02 * raw - 1.5 cm" in result.stdout
    listed = json.loads(run_cli("calibrate", "show", "--json", cwd=tmp_path).stdout)
    assert [("error" in row) for row in listed] == [False, True]


def test_run_refuses_a_bad_calibration_before_touching_the_arm(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    bad = tmp_path / "cal.json"
    bad.write_text('{"scale": 0, "offset_cm": 0}')
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(20.0)) as sensor:
        code, out, err = finish(start_run(sensor.path, arm.path, log, "--calibration", str(bad)))
    assert code == 2 and f"{bad}: scale: expected a positive finite number" in err
    assert "Personality" not in out and not log.exists() and arm.sent_targets() == []


# --- kept per sensor, announced when used -----------------------------------------------


def test_file_names_by_serial_number_else_by_port(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AVOIDCTL_CONFIG_DIR", str(tmp_path))
    folder = tmp_path / "calibration"
    assert cal.default_path("85736323938351F0E1A1", "/dev/ttyACM0") == (
        folder / "85736323938351F0E1A1.json"
    )
    assert cal.default_path(None, "/dev/ttyACM0") == folder / "port-dev-ttyACM0.json"
    assert cal.default_path(None, "socket://10.0.0.5:7000") == (
        folder / "port-socket-10.0.0.5-7000.json"
    )
    assert cal.default_path("../../etc/x", "/dev/ttyACM0").parent == folder
    assert cal.default_path(None, "/dev/ttyACM0") != cal.default_path(None, "/dev/ttyACM1")
    assert cal.serial_number_of("socket://localhost:1") is None
    assert cal.serial_number_of(str(tmp_path / "no-such-port")) is None


def test_a_sensor_without_serial_number_is_calibrated_and_found_by_its_port(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, arm: VirtualMyCobot
) -> None:
    """`calibrate sensor --sensor PORT` saves by port; `run --sensor PORT` finds it,
    names it in the briefing, the plain view and the sidecar, and applies it; another
    port's file (or another sensor's) is never used."""
    monkeypatch.setenv("AVOIDCTL_CONFIG_DIR", str(tmp_path / "config"))
    pairs = pairs_csv(tmp_path / "pairs.csv", {10: (10 + 3) / 1.1, 60: (60 + 3) / 1.1})
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(20.0)) as sensor:
        saved = run_cli("calibrate", "sensor", "--from-csv", str(pairs), "--sensor", sensor.path)
        assert saved.returncode == 0, saved.stderr
        path = cal.default_path(None, sensor.path)
        assert f"saved to {path}" in saved.stdout and path.name.startswith("port-")
        other = cal.default_path(None, "/dev/ttyACM9")
        other.write_text('{"scale": 1.2, "offset_cm": 4}')
        code, out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "1.5"))
    assert code == 0, err
    named = f"{path} (distance = 1.1 * raw - 3 cm)"
    assert f"Sensor calibration: {named}; the distances below are true distances." in out
    assert f"sensor calibration: {named}" in out  # the plain view's
    side = json.loads(log.with_suffix(".run.json").read_text())
    recorded = side["calibration"]
    assert recorded == {
        "path": str(path),
        "scale": recorded["scale"],
        "offset_cm": recorded["offset_cm"],
    }
    assert (recorded["scale"], recorded["offset_cm"]) == (pytest.approx(1.1), pytest.approx(-3.0))
    assert named in side["briefing"][1]
    last = rows(log)[-1]
    assert float(last["distance_cm"]) == pytest.approx(1.1 * 20.0 - 3, abs=1e-6)


def test_an_older_shared_default_json_is_not_applied_and_says_how_to_keep_it(
    tmp_path: Path, arm: VirtualMyCobot
) -> None:
    legacy = tmp_path / "config" / "calibration" / "default.json"
    legacy.parent.mkdir(parents=True)
    legacy.write_text(json.dumps({"scale": 2.0, "offset_cm": 5.0}))
    log = tmp_path / "run.csv"
    with VirtualArduino(hand_at(20.0)) as sensor:
        code, out, err = finish(start_run(sensor.path, arm.path, log, "--duration", "1"))
    assert code == 0, err
    assert f"{legacy} (an older avoidctl's" in err
    own = legacy.with_name(cal.default_path(None, sensor.path).name)
    assert f"rename it to {own}, or give --calibration {legacy}" in err
    assert "Sensor calibration: none" in out
    assert json.loads(log.with_suffix(".run.json").read_text())["calibration"] is None
    assert rows(log)[-1]["distance_cm"] == "20.0"


def test_the_live_panel_names_the_calibration(monkeypatch: pytest.MonkeyPatch) -> None:
    import rich.console

    screen, real = io.StringIO(), rich.console.Console

    def console() -> rich.console.Console:
        return real(file=screen, force_terminal=True, width=160)

    monkeypatch.setattr(rich.console, "Console", console)
    pipe = pipeline()
    _, frame, command = step_one(pipe, pipe.start(), 20.0)
    active = {"path": "/cfg/calibration/port-dev-ttyACM0.json", "scale": 1.1, "offset_cm": -3.0}
    view = LiveView()
    view.show(Snapshot(0.0, frame, command, pipe.params, 10.0, 1.0, 0, LineStats(), "", active))
    view.close()
    assert "/cfg/calibration/port-dev-ttyACM0.json (distance = 1.1 * raw - 3 cm)" in (
        screen.getvalue()
    )


# --- the briefing's distances are true distances ----------------------------------------


@pytest.mark.parametrize("relationship", ["acquaintance", "stranger"])
def test_the_briefings_times_are_those_of_the_true_distance(relationship: str) -> None:
    """With distance = 1.1 * raw - 3, "a hand held at 50 cm" is a hand truly at 50 cm (the
    sensor reads 53/1.1 for it), not one the sensor reads at 50 (truly at 52 cm)."""
    plain = pipeline(relationship, "medium")
    scale, offset = 1.1, -3.0
    calibrated = Pipeline.build(plain.setup, plain.relationship, plain.dominance, (scale, offset))
    active = {"path": "cal.json", "scale": scale, "offset_cm": offset}
    said = briefing(calibrated, active)
    assert said[1].startswith("Sensor calibration: cal.json (distance = 1.1 * raw - 3 cm)")
    assert said[2:] == briefing(plain)[2:]  # the same times as uncalibrated, at true cm
    timed = [line for line in said if line.startswith("A hand held at") and " after " in line]
    assert timed
    for line in timed:
        true_cm = float(line.split(" at ")[1].split(" cm")[0])
        stated_s = float(line.split(" after ")[1].split(" s")[0])
        raw = (true_cm - offset) / scale  # what the sensor reads for a hand truly there
        _, frames, _ = calibrated.advance(calibrated.start(), [raw] * 300)
        assert frames.first + int(frames.fired.argmax()) == round(stated_s * FPS), line


# --- the released servos are held again whatever signal comes ---------------------------


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT])
def test_a_signal_while_posing_holds_the_servos_and_writes_nothing(
    tmp_path: Path, sig: signal.Signals
) -> None:
    profile = copy_profile(tmp_path)
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        proc = pose_calibration(cobot, profile, tmp_path, "--yes")
        wait_for(proc, "neutral waiting pose")
        assert not cobot.state.servos_held
        cobot.state.angles = [10.0, -20.0, -40.0, -20.0, 5.0, 0.0]
        proc.send_signal(sig)
        _out, err = proc.communicate(timeout=30)
        assert proc.returncode == 128 + sig, err
        assert f"interrupted by {sig.name}: the servos are held" in err
        assert cobot.state.servos_held
    assert profile.read_text() == DEFAULT_PROFILE.read_text()


def test_sigterm_while_recording_a_motion_holds_the_servos(tmp_path: Path) -> None:
    (tmp_path / "motions").mkdir()
    with VirtualMyCobot(angles=NEUTRAL) as cobot:
        args = ["record", "half", "--kind", "endurance", "--arm", cobot.path, "--yes"]
        proc = interactive("motions", *args, cwd=tmp_path)
        wait_for(proc, "Enter: keyframe")
        say(proc, "\n")
        wait_for(proc, "keyframe 1")
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=30)
        assert proc.returncode == 143 and "servos are held" in err
        assert cobot.state.servos_held
    assert list((tmp_path / "motions").iterdir()) == []
