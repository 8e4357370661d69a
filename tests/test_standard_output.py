"""`--out -` is standard output (replay's frames, export's CSV and MCAP), with what the
command says on standard error; and a stream's name is written as it is, never renamed
onto: `export --out /dev/stdout` with standard output sent to a file replaced
/dev/stdout itself with a file."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from conftest import EXAMPLES, run_cli

LOG = str(EXAMPLES / "friend_hand_stays.csv")


def _to_file(args: list[str], out: Path, cwd: Path) -> subprocess.CompletedProcess[bytes]:
    """``avoidctl ARGS`` with its standard output sent to the file ``out``."""
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(cwd)}
    with out.open("wb") as handle:
        return subprocess.run(
            [sys.executable, "-m", "avoidctl", *args],
            stdout=handle,
            stderr=subprocess.PIPE,
            cwd=cwd,
            env=env,
            timeout=60,
        )


def test_replay_and_export_write_standard_output_for_a_dash(tmp_path: Path) -> None:
    frames = tmp_path / "frames.csv"
    assert run_cli("replay", LOG, "-r", "friend", "--out", str(frames)).returncode == 0
    piped = run_cli("replay", LOG, "-r", "friend", "--out", "-")
    assert piped.returncode == 0, piped.stderr
    assert piped.stdout == frames.read_text()  # the frames alone
    assert "frames written to /dev/stdout" in piped.stderr  # the summary beside them
    for fmt in ("csv", "mcap"):
        kept = tmp_path / f"kept.{fmt}"
        assert run_cli("export", str(frames), "--format", fmt, "--out", str(kept)).returncode == 0
        streamed = tmp_path / f"streamed.{fmt}"
        done = _to_file(["export", str(frames), "--format", fmt, "--out", "-"], streamed, tmp_path)
        assert done.returncode == 0, done.stderr
        assert streamed.read_bytes() == kept.read_bytes()  # nothing said into it
        assert b"/dev/stdout: 90 frames as " + fmt.encode() in done.stderr
        assert os.path.islink("/dev/stdout")  # still the stream's name, not a file
    both = run_cli("replay", LOG, "--out", "-", "--json")
    assert both.returncode == 2 and "give one" in both.stderr


def test_a_streams_name_is_never_renamed_onto(tmp_path: Path) -> None:
    """A name of the process's standard output as /dev/stdout is (a link of the test's
    own, so that a regression replaces it, not the machine's)."""
    frames = tmp_path / "frames.csv"
    assert run_cli("replay", LOG, "-r", "friend", "--out", str(frames)).returncode == 0
    stdout = tmp_path / "stdout"
    stdout.symlink_to("/proc/self/fd/1")
    out = tmp_path / "out.mcap"
    for args in (
        ["export", str(frames)],
        ["replay", LOG],
        ["sweep", LOG, "-r", "friend", "--param", "decay=0.7"],
    ):
        done = _to_file([*args, "--out", str(stdout)], out, tmp_path)
        assert done.returncode == 0, done.stderr
        assert stdout.is_symlink(), args  # written through, not replaced by a file
        assert out.stat().st_size > 0
    assert not list(tmp_path.glob("*.partial"))
