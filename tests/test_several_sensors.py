"""Several sensors on one Arduino: the multi-value line, the fusion, the profile's
``sensors`` section, the virtual multi-sensor Arduino over pyserial, and a real
``avoidctl run`` whose log keeps each sensor's reading and replays to the same bytes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import serial

from avoidctl.analysis.replay.stepping import replay
from avoidctl.config.ir_curve import fit_ir
from avoidctl.config.pipeline import Pipeline, load
from avoidctl.config.profile import load_profile
from avoidctl.devices.sensor import NO_ECHO, LineReader, parse_line, parse_values
from avoidctl.devices.virtual.arduino import VirtualArduino
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.devices.virtual.scenes import WALL_CM, side
from avoidctl.errors import InputError
from avoidctl.records.calibration_tables import pairs_from_csv
from avoidctl.records.distance_log import read_distance_log
from avoidctl.records.frame_log import FRAME_COLUMNS
from avoidctl.step.fusion import Fusion
from avoidctl.step.names import Dominance, RelationshipName
from conftest import DEFAULT_PROFILE, REPO, run_cli
from harness import NEUTRAL, assert_arm_safe, finish, rows, start_run

SENSORS = """
sensors:
  fusion: nearest
  each:
    - name: left
    - name: front
      offset_cm: -1.0
    - name: right
"""


def profile_with(tmp_path: Path, section: str) -> Path:
    path = tmp_path / "three.yaml"
    path.write_text(DEFAULT_PROFILE.read_text() + section)
    return path


def test_multi_value_lines_and_every_single_value_form() -> None:
    for line, value in [
        ("23.4", 23.4),
        ("23 cm", 23.0),
        ("Distance: 23.4 cm", 23.4),
        ("Ping: 23cm", 23.0),
    ]:
        assert parse_line(line) == value and parse_values(line) == (value,)
    assert parse_values("none") == (NO_ECHO,)
    assert parse_values("23.4,none,87.0") == (23.4, NO_ECHO, 87.0)
    assert parse_values("S1: 23 cm; S2: none") == (23.0, NO_ECHO)
    assert parse_values("12.5\t30") == (12.5, 30.0)
    for bad in ("23.4,", "23.4,abc", "-1,2", ",", "x" * 300):
        assert parse_values(bad) is None, bad
    reader = LineReader(sensors=3)
    lines = reader.feed_lines(b"23.4,none,87.0\r\n23.4,5\n1,2,3,4\n9,8,7\n")
    assert lines == [(23.4, NO_ECHO, 87.0), (9.0, 8.0, 7.0)]
    assert reader.stats.bad == 2 and reader.stats.readings == 5 and reader.stats.no_echo == 1
    one = LineReader()  # one sensor: a line of two values is not a reading
    assert one.feed_all(b"23,4\n42\n") == [42.0] and one.stats.bad == 1


def test_fusion_nearest_and_median_with_missing_readings() -> None:
    raw = np.array(
        [
            [30.0, 80.0, 50.0],
            [math.nan, 80.0, 50.0],
            [math.nan, math.nan, math.nan],
            [40.0, math.nan, 20.0],
        ]
    )
    nearest = Fusion("nearest", (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)).fuse(raw)
    np.testing.assert_array_equal(nearest, [30.0, 50.0, math.nan, 20.0])
    median = Fusion("median", (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)).fuse(raw)
    np.testing.assert_array_equal(median, [50.0, 65.0, math.nan, 30.0])
    calibrated = Fusion("nearest", (2.0, 1.0, 1.0), (0.0, 0.0, -10.0))  # each, then fused
    np.testing.assert_array_equal(calibrated.fuse(raw), [40.0, 40.0, math.nan, 10.0])
    assert calibrated.fuse_frame([None, None, None]) is None
    assert calibrated.fuse_frame([10.0, None, 100.0]) == 20.0


def test_side_scene_is_seen_by_sensor_one_first() -> None:
    scene = side(3)
    first = next(frame for frame in scene if min(frame) < WALL_CM)
    assert first[0] < WALL_CM and first[1:] == (WALL_CM, WALL_CM)
    assert any(frame[1] <= 10.0 for frame in scene)  # then it comes close in front


def test_sim_arduino_serves_three_sensors_over_pyserial(tmp_path: Path) -> None:
    link = tmp_path / "ttyACM-multi"
    command = [sys.executable, "-m", "avoidctl", "sim", "arduino", "--sensors", "3"]
    proc = subprocess.Popen(
        [*command, "--scenario", "side", "--link", str(link)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and "virtual Arduino on" in proc.stdout.readline()
        with serial.Serial(str(link), 115200, timeout=2) as port:
            port.reset_input_buffer()
            port.readline()  # perhaps a part line
            lines = [port.readline().decode().strip() for _ in range(5)]
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    reader = LineReader(sensors=3)
    assert len(reader.feed_lines("\n".join(lines).encode() + b"\n")) == 5, lines
    assert reader.stats.bad == 0


def test_run_logs_each_sensor_and_the_log_replays_exactly(tmp_path: Path) -> None:
    profile = profile_with(tmp_path, SENSORS)
    log = tmp_path / "run.csv"
    # the hand in front of the middle sensor only; the right one hears no echo
    scene = [(WALL_CM, 30.0, None)] * 600
    with VirtualArduino(scene, sensors=3) as sensor, VirtualMyCobot(angles=NEUTRAL) as arm:
        proc = start_run(sensor.path, arm.path, log, "-p", str(profile), "--duration", "2")
        code, _out, err = finish(proc)
        assert code == 0, err
        assert_arm_safe(arm)
    header = log.read_text().splitlines()[0].split(",")
    assert header == [*FRAME_COLUMNS, "distance_raw_cm_1", "distance_raw_cm_2", "distance_raw_cm_3"]
    frames = rows(log)
    read = [r for r in frames if r["distance_raw_cm_2"]]
    assert len(read) >= 12
    for r in read:  # nearest, after the front sensor's offset of -1 cm
        assert (r["distance_raw_cm_1"], r["distance_raw_cm_3"]) == ("400.0", "")
        assert float(r["distance_raw_cm"]) == float(r["distance_raw_cm_2"]) - 1.0 == 29.0
    assert any(r["event"] == "avoid" for r in frames)
    replayed = tmp_path / "replayed.csv"
    result = run_cli("replay", str(log), "--out", str(replayed))
    assert result.returncode == 0, result.stderr
    assert replayed.read_bytes() == log.read_bytes()
    # the same readings under the median fusion: the hand seen by one sensor of two
    median = tmp_path / "median.csv"
    setup = load(str(profile), ["sensors.fusion=median"])
    replay(
        Pipeline.build(setup, RelationshipName.friend, Dominance.high),
        read_distance_log(log),
        median,
    )
    again = rows(median)
    assert [r["distance_raw_cm_2"] for r in again] == [r["distance_raw_cm_2"] for r in frames]
    assert {r["distance_raw_cm"] for r in again if r["distance_raw_cm_2"]} == {"214.5"}
    assert not any(r["event"] == "avoid" for r in again)


@pytest.mark.parametrize(
    ("section", "line", "message"),
    [
        ("sensors:\n  count: 2\n  each:\n    - name: a\n", 1, "count is 2 but each lists 1"),
        ("sensors:\n  each:\n    - name: a\n    - name: a\n", 1, "its own name"),
        ("sensors:\n  count: 3\n  fusion: mean\n", 3, "'nearest' or 'median'"),
        ("sensors:\n  count: 5\n", 2, "less than or equal to 4"),
        ("sensors:\n  each:\n    - name: a\n      scale: 0\n", 4, "greater than 0"),
        ("sensors:\n  each: []\n", 1, "each lists 0 sensors"),
        ("sensors:\n  count: 2\n  fuse: median\n", 3, "fuse"),
    ],
)
def test_a_wrong_sensors_section_names_file_line_and_field(
    tmp_path: Path, section: str, line: int, message: str
) -> None:
    profile = profile_with(tmp_path, section)
    with pytest.raises(InputError) as info:
        load_profile(str(profile))
    at = len(DEFAULT_PROFILE.read_text().splitlines()) + line
    assert f"three.yaml:{at}: sensors" in str(info.value) and message in str(info.value)


def test_a_wrong_sensors_section_exits_2_without_a_traceback(tmp_path: Path) -> None:
    profile = profile_with(tmp_path, "sensors:\n  count: 3\n  fusion: mean\n")
    result = run_cli("replay", str(REPO / "examples" / "friend_hand_stays.csv"), "-p", str(profile))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "three.yaml:" in result.stderr and "sensors.fusion" in result.stderr


def test_calibrate_sensor_ir_fits_the_sharp_power_law(tmp_path: Path) -> None:
    """Pairs from a GP2Y0A21-like curve (k 27.7, p -1.15) with jitter, a spike and
    nothing-in-range readings: the fit finds the curve, and prints the sketch's lines."""
    lines = ["true_cm,volts"]
    for true_cm in (10, 15, 20, 30, 45, 60, 80):
        volts = (true_cm / 27.7) ** (1 / -1.15)
        lines += [f"{true_cm},{volts * (1 + jitter):.4f}" for jitter in (-0.01, 0.0, 0.01)]
    lines += ["30,2.9", "80,0.02"]  # a spike (the median keeps it out), and nothing seen
    pairs = tmp_path / "ir.csv"
    pairs.write_text("\n".join(lines) + "\n")
    result = run_cli("calibrate", "sensor", "--ir", "--from-csv", str(pairs), "--json")
    assert result.returncode == 0, result.stderr
    fit = json.loads(result.stdout)
    assert fit["k"] == pytest.approx(27.7, rel=0.01) and fit["p"] == pytest.approx(-1.15, abs=0.01)
    assert fit["rms_residual_cm"] < 0.5 and len(fit["points"]) == 7
    curve = fit_ir(pairs_from_csv(pairs))
    k_line, p_line = curve.sketch_lines()  # as the sketch declares them
    assert k_line.startswith("const float IR_K = 27.7") and k_line.endswith(";")
    assert p_line.startswith("const float IR_P = -1.1") and p_line.endswith(";")
    swapped = tmp_path / "swapped.csv"
    swapped.write_text("volts,true_cm\n" + "\n".join(lines[1:]) + "\n")
    with pytest.raises(InputError, match=r"swapped\.csv:2: true_cm, volts: .* swapped"):
        pairs_from_csv(swapped)
    broken = tmp_path / "broken.csv"
    broken.write_text("true_cm,volts\n10,2.2\n20,abc\n")
    with pytest.raises(InputError, match=r"broken\.csv:3: true_cm, volts"):
        pairs_from_csv(broken)
    with pytest.raises(InputError, match="two true distances"):
        fit_ir([(20.0, 1.3), (20.0, 1.31), (40.0, 0.05)])
