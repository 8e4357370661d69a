"""Foxglove without ROS: `avoidctl run --sim --foxglove` as a real process, read by a plain
WebSocket client that speaks the protocol as the Foxglove app does (subprotocol
foxglove.sdk.v1: serverInfo, advertise, subscribe, binary message data), each message
decoded against the schema the server advertised (JSON, or protobuf from its descriptor
set) and compared with the run's frame log; and `export --schemas foxglove`, read with
the official MCAP reader and its protobuf decoder."""

from __future__ import annotations

import base64
import json
import math
import os
import socket
import struct
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from websockets.sync.client import connect

from avoidctl.cli.options import with_optional_values
from avoidctl.records.foxglove_channels import ARM_CHAIN, JSON_SCHEMAS
from conftest import DEFAULT_PROFILE, EXAMPLES, REPO, run_cli
from harness import rows

JOINTS = [joint for joint, *_ in ARM_CHAIN]
THREE_SENSORS = "\nsensors:\n  fusion: nearest\n  count: 3\n"
JSON_CHANNELS = {
    "/avoidctl/range": "avoidctl.Range",
    "/avoidctl/range/1": "avoidctl.Range",
    "/avoidctl/range/2": "avoidctl.Range",
    "/avoidctl/range/3": "avoidctl.Range",
    "/avoidctl/dislike": "avoidctl.Dislike",
    "/avoidctl/momentary": "avoidctl.Momentary",
    "/avoidctl/phase": "avoidctl.Phase",
}
PROTOBUF_CHANNELS = {
    "/avoidctl/joint_targets": "foxglove.JointStates",
    "/tf": "foxglove.FrameTransforms",
    "/avoidctl/events": "foxglove.Log",
}
PER_FRAME = [*JSON_CHANNELS, "/avoidctl/joint_targets", "/tf"]


def _protobuf_class(schema_name: str, descriptor_set: bytes) -> Any:
    """The message class of ``schema_name`` built from a FileDescriptorSet alone."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def _stamp_ns(stamp: Any) -> int:
    if isinstance(stamp, dict):
        return int(stamp["sec"]) * 10**9 + int(stamp["nsec"])
    return int(stamp.seconds) * 10**9 + int(stamp.nanos)


def _check_frame(topic: str, message: Any, row: dict[str, str], e_th: float, e_max: float) -> None:
    """One decoded message against its frame's row of the log."""
    number = {k: float(v) for k, v in row.items() if k.startswith(("distance_cm", "target"))}
    if topic == "/avoidctl/range":
        assert message["distance_cm"] == number["distance_cm"]
        assert message["range_m"] == number["distance_cm"] / 100
    elif topic.startswith("/avoidctl/range/"):
        raw = row[f"distance_raw_cm_{topic.rpartition('/')[2]}"]
        assert message["distance_cm"] == (float(raw) if raw else None)
    elif topic == "/avoidctl/dislike":
        assert (message["s"], message["e_th"], message["e_max"]) == (float(row["s"]), e_th, e_max)
        assert message["e_th_eff"] == float(row["tolerance_eff"])  # as the step had it
    elif topic == "/avoidctl/momentary":
        assert message["n"] == float(row["n"])
    elif topic == "/avoidctl/phase":
        assert (message["phase"], message["motion"]) == (row["phase"], row["motion"])
        assert (message["felt_phase"], message["event"]) == (row["felt_phase"], row["event"])
    elif topic == "/avoidctl/joint_targets":
        assert [j.name for j in message.joints] == JOINTS
        targets = [math.radians(number[f"target_j{j}"]) for j in range(1, 7)]
        assert [j.position for j in message.joints] == targets
    else:  # /tf: the URDF's chain, each link turned about its z axis by its joint's target
        chain = [(t.parent_frame_id, t.child_frame_id) for t in message.transforms]
        assert chain == [(parent, child) for _, parent, child, *_ in ARM_CHAIN]
        first = message.transforms[0]  # joint 1's origin has no rpy: the turn alone
        half = math.radians(number["target_j1"]) / 2
        assert first.rotation.z == pytest.approx(math.sin(half), abs=1e-12)
        assert first.rotation.w == pytest.approx(math.cos(half), abs=1e-12)
        assert (first.translation.x, first.translation.z) == (0.0, ARM_CHAIN[0][3][2])


def _serving_url(proc: subprocess.Popen[str], timeout_s: float = 60) -> str:
    """The address the run says it serves on (it was given port 0: any free one)."""
    assert proc.stderr is not None
    deadline = time.monotonic() + timeout_s
    said: list[str] = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if "serving each frame to Foxglove on " in line:
            return line.split(" on ", 1)[1].split()[0]
        if not line and proc.poll() is not None:
            break
        said.append(line)
    raise AssertionError(f"the run never said where it serves: {''.join(said)}")


def _receive(url: str, frames_wanted: int) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """Connect as the Foxglove app does, subscribe to every advertised channel and decode
    each message with the schema the server advertised, until ``frames_wanted`` frames
    and an avoidance event are in; the advertised channels and the messages by topic, each
    as (receive timestamp, decoded)."""
    with connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=30) as ws:  # type: ignore[list-item]
        assert ws.subprotocol == "foxglove.sdk.v1"
        assert json.loads(ws.recv(timeout=30))["op"] == "serverInfo"
        channels: dict[int, dict[str, Any]] = {}
        while len(channels) < len(JSON_CHANNELS) + len(PROTOBUF_CHANNELS):
            sent = json.loads(ws.recv(timeout=30))
            if sent["op"] == "advertise":
                channels.update({c["id"]: c for c in sent["channels"]})
        subscriptions = [{"id": i, "channelId": c} for i, c in enumerate(channels)]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
        by_subscription = {s["id"]: channels[s["channelId"]] for s in subscriptions}
        decoders = {
            c["topic"]: _protobuf_class(c["schemaName"], base64.b64decode(c["schema"]))
            for c in channels.values()
            if c["encoding"] == "protobuf"
        }
        got: dict[str, list[Any]] = defaultdict(list)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            data = ws.recv(timeout=60)
            if isinstance(data, str):
                continue  # status and the like
            assert data[0] == 0x01  # message data
            subscription, received_ns = struct.unpack_from("<IQ", data, 1)
            channel, payload = by_subscription[subscription], data[13:]
            topic = channel["topic"]
            if channel["encoding"] == "json":
                decoded = json.loads(payload)
            else:
                decoded = decoders[topic].FromString(payload)
            got[topic].append((received_ns, decoded))
            if len(got["/tf"]) >= frames_wanted and got["/avoidctl/events"]:
                break
    return {c["topic"]: c for c in channels.values()}, got


def test_a_live_run_in_foxglove_is_its_frame_log(tmp_path: Path) -> None:
    profile = tmp_path / "three.yaml"
    profile.write_text(DEFAULT_PROFILE.read_text() + THREE_SENSORS)
    log = tmp_path / "run.csv"
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")}
    command = [sys.executable, "-m", "avoidctl", "run", "--sim", "--no-live", "-p", str(profile)]
    command += ["--foxglove", "127.0.0.1:0", "--duration", "12", "--log", str(log)]
    proc = subprocess.Popen(
        command, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        advertised, got = _receive(_serving_url(proc), frames_wanted=20)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    for topic, name in {**JSON_CHANNELS, **PROTOBUF_CHANNELS}.items():
        channel = advertised[topic]
        assert channel["schemaName"] == name
        json_channel = topic in JSON_CHANNELS
        assert channel["encoding"] == ("json" if json_channel else "protobuf")
        assert channel["schemaEncoding"] == ("jsonschema" if json_channel else "protobuf")
    sidecar = json.loads(log.with_suffix(".run.json").read_text())
    tolerance = sidecar["profile"]["relationships"][sidecar["relationship"]]
    e_th, e_max = float(tolerance["tolerance"]), float(tolerance["max_dislike"])
    frames = {int(r["frame"]): r for r in rows(log)}
    start_ns = round(sidecar["first_frame_unix_s"] * 1e9)
    for topic in PER_FRAME:
        assert len(got[topic]) >= 20, topic
        for received_ns, message in got[topic]:
            if isinstance(message, dict):
                stamp = message["timestamp"]
            elif topic == "/tf":
                stamp = message.transforms[0].timestamp
            else:
                stamp = message.timestamp
            frame_ns = _stamp_ns(stamp)
            assert received_ns == frame_ns  # the log time is the frame's stamp
            # the frame of that stamp: the stamp is its measured start on the wall clock
            frame = min(
                frames, key=lambda f: abs(start_ns + float(frames[f]["time_s"]) * 1e9 - frame_ns)
            )
            if isinstance(message, dict):
                assert message["frame"] == frame
            _check_frame(topic, message, frames[frame], e_th, e_max)
    events = [e.message for _, e in got["/avoidctl/events"]]
    fired = [f for f, r in frames.items() if r["event"] == "avoid"]
    assert any(
        e.startswith(f"frame {f}: avoidance '{frames[f]['motion']}'") for f in fired for e in events
    )


@pytest.fixture(scope="module")
def frame_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A replay's frame log of the glitchy approach: idle, endurance and avoidance; no
    sidecar, so no profile it could say it ran under."""
    log = tmp_path_factory.mktemp("foxglove") / "frames.csv"
    source = EXAMPLES / "approach_retreat_glitches.csv"
    done = run_cli("replay", str(source), "-r", "acquaintance", "--out", str(log))
    assert done.returncode == 0, done.stderr
    return log


@pytest.fixture(scope="module")
def run_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated run's log, with its sidecar: the run's clock and profile."""
    folder = tmp_path_factory.mktemp("foxglove-run")
    log = folder / "run.csv"
    done = run_cli("run", "--sim", "--no-live", "--duration", "6", "--log", str(log), cwd=folder)
    assert done.returncode == 0, done.stderr
    return log


def _exported(log: Path, out: Path) -> dict[str, list[Any]]:
    """``export --schemas foxglove`` of the log, read back with the official MCAP reader:
    by topic, (message record, decoded) with JSON as JSON and protobuf by its decoder."""
    done = run_cli("export", str(log), "--schemas", "foxglove", "--out", str(out))
    assert done.returncode == 0, done.stderr
    by_topic: dict[str, list[Any]] = defaultdict(list)
    with out.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for schema, channel, record in reader.iter_messages():
            assert schema is not None and (schema.encoding, channel.message_encoding) in (
                ("jsonschema", "json"),
                ("protobuf", "protobuf"),
            )
            if schema.encoding == "jsonschema":
                assert schema.name == JSON_CHANNELS[channel.topic]
                by_topic[channel.topic].append((record, json.loads(record.data)))
            else:
                assert schema.name == PROTOBUF_CHANNELS[channel.topic]
        for _, channel, record, decoded in reader.iter_decoded_messages(
            topics=list(PROTOBUF_CHANNELS)
        ):
            by_topic[channel.topic].append((record, decoded))
    return by_topic


def _check_export(log: Path, by_topic: dict[str, list[Any]], e_th: Any, e_max: Any) -> None:
    """Every frame once on every channel, with the log's values, at the frame's time."""
    frames = rows(log)
    sidecar = log.with_suffix(".run.json")
    start_ns = (
        round(json.loads(sidecar.read_text())["first_frame_unix_s"] * 1e9)
        if sidecar.exists()
        else 0
    )
    one_sensor = [t for t in PER_FRAME if not t.startswith("/avoidctl/range/")]
    fired = [r for r in frames if r["event"] == "avoid"]
    assert fired  # the log has avoidances for the events log to say
    assert sorted(by_topic) == sorted([*one_sensor, "/avoidctl/events"])
    for topic in one_sensor:
        assert len(by_topic[topic]) == len(frames), topic
        for (record, message), row in zip(by_topic[topic], frames, strict=True):
            assert record.log_time == start_ns + round(float(row["time_s"]) * 1e9)
            if isinstance(message, dict):
                assert message["frame"] == int(row["frame"])
            _check_frame(topic, message, row, e_th, e_max)
    assert len(by_topic["/avoidctl/events"]) == len(fired)
    for (_, entry), row in zip(by_topic["/avoidctl/events"], fired, strict=True):
        assert entry.message.startswith(f"frame {row['frame']}: avoidance '{row['motion']}'")


def test_the_foxglove_mcap_of_a_run_has_its_clock_and_thresholds(
    tmp_path: Path, run_log: Path
) -> None:
    sidecar = json.loads(run_log.with_suffix(".run.json").read_text())
    relationship = sidecar["profile"]["relationships"][sidecar["relationship"]]
    by_topic = _exported(run_log, tmp_path / "run.mcap")
    _check_export(run_log, by_topic, relationship["tolerance"], relationship["max_dislike"])


def test_the_foxglove_mcap_of_a_replay_has_no_thresholds_it_cannot_know(
    tmp_path: Path, frame_log: Path
) -> None:
    _check_export(frame_log, _exported(frame_log, tmp_path / "frames.mcap"), None, None)


def test_the_foxglove_mcap_goes_to_standard_output(tmp_path: Path, frame_log: Path) -> None:
    """--out - is a pipe: the SDK's writer goes forward only, and the file is the same."""
    command = [sys.executable, "-m", "avoidctl", "export", str(frame_log), "--schemas"]
    piped = subprocess.run([*command, "foxglove", "--out", "-"], capture_output=True, timeout=120)
    assert piped.returncode == 0, piped.stderr
    (tmp_path / "piped.mcap").write_bytes(piped.stdout)
    by_topic = _exported(frame_log, tmp_path / "file.mcap")
    with (tmp_path / "piped.mcap").open("rb") as handle:
        records = [m for _, _, m in make_reader(handle).iter_messages()]
    assert len(records) == sum(len(v) for v in by_topic.values())


def test_the_port_in_use_is_one_line_and_exit_2(tmp_path: Path) -> None:
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        log = tmp_path / "run.csv"
        done = run_cli(
            "run",
            "--sim",
            "--no-live",
            "--foxglove",
            f"127.0.0.1:{port}",
            "--log",
            str(log),
            "--duration",
            "1",
            cwd=tmp_path,
        )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines == [
        f"avoidctl: error: --foxglove: cannot serve Foxglove on 127.0.0.1:{port}: Failed to "
        "bind port: Address already in use (os error 98); give another --foxglove HOST:PORT "
        "(port 0: any free one), or end what holds it"
    ]
    assert not log.exists()  # it ended before its first frame


def test_foxglove_mistakes_are_named(tmp_path: Path, frame_log: Path) -> None:
    done = run_cli("run", "--sim", "--no-live", "--foxglove", "nowhere", cwd=tmp_path)
    assert done.returncode == 2 and "--foxglove: 'nowhere' is not HOST:PORT" in done.stderr
    csv_out = ["--format", "csv", "--out", str(tmp_path / "out.csv")]
    done = run_cli("export", str(frame_log), *csv_out, "--schemas", "foxglove")
    assert done.returncode == 2 and "--schemas is for --format mcap" in done.stderr
    mcap_out = ["--out", str(tmp_path / "out.mcap"), "--schemas", "foxglove"]
    done = run_cli("export", str(frame_log), *mcap_out, "--ros2-distro", "humble")
    assert done.returncode == 2 and "--ros2-distro is for --schemas ros2" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("argv", [["run", "--sim", "--foxglove"], ["run", "--export"]])
def test_without_the_sdk_it_says_what_to_install(
    tmp_path: Path, frame_log: Path, argv: list[str]
) -> None:
    """As where the foxglove extra is not installed: the SDK cannot be imported."""
    hide = "import sys; sys.modules['foxglove'] = None; from avoidctl.cli import main; main()"
    if argv[1] == "--export":
        argv = [
            "export",
            str(frame_log),
            "--schemas",
            "foxglove",
            "--out",
            str(tmp_path / "x.mcap"),
        ]
    else:
        argv = [*argv, "--no-live", "--duration", "1", "--log", str(tmp_path / "run.csv")]
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")}
    proc = subprocess.run(
        [sys.executable, "-c", hide, *argv], capture_output=True, text=True, timeout=120, env=env
    )
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'avoidctl[foxglove]'" in proc.stderr and "Traceback" not in proc.stderr


def test_foxglove_alone_is_the_default_address() -> None:
    default = "--foxglove=127.0.0.1:8765"
    assert with_optional_values(["run", "--foxglove"]) == ["run", default]
    assert with_optional_values(["run", "--foxglove", "--sim"]) == ["run", default, "--sim"]
    given = ["run", "--foxglove", "0.0.0.0:9000", "--sim"]
    assert with_optional_values(given) == given


def test_the_layout_shows_channels_the_run_serves() -> None:
    """Each panel of foxglove/avoidctl-layout.json reads a topic and field that the
    channels have (a renamed field would leave a plot empty), and every panel is placed."""
    layout = json.loads((REPO / "foxglove" / "avoidctl-layout.json").read_text())
    served = {topic: JSON_SCHEMAS[name]["properties"] for topic, name in JSON_CHANNELS.items()}
    paths = [
        p["value"] for config in layout["configById"].values() for p in config.get("paths", [])
    ]
    assert len(paths) == 8
    for value in paths:
        topic, _, field = value.partition(".")
        assert field in served[topic], value
    configs = layout["configById"]
    assert configs["RosOut!events"]["topicToRender"] == "/avoidctl/events"
    assert set(configs["3D!arm"]["topics"]) == {"/tf"}
    assert configs["3D!arm"]["followTf"] == ARM_CHAIN[0][1]

    def placed(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else placed(node["first"]) + placed(node["second"])

    assert sorted(placed(layout["layout"])) == sorted(configs)
