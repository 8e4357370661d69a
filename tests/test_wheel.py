"""A built wheel, installed in a fresh virtual environment, works from any folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

from conftest import EXAMPLES, REPO


def test_wheel_finds_its_profiles_and_motions_from_another_folder(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(dist),
            str(REPO),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next(dist.glob("avoidctl-*.whl"))
    env_dir = tmp_path / "venv"
    venv.create(env_dir)  # no pip of its own: this environment's pip installs into it
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # install the wheel alone; its dependencies come from this test environment
    pip = [sys.executable, "-m", "pip", "--python", str(python)]
    subprocess.run(
        [*pip, "install", "--no-deps", "-q", str(wheel)],
        check=True,
        capture_output=True,
    )
    (site / "zz_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "AVOIDCTL_CONFIG_DIR": str(tmp_path / "config")}
    env.pop("PYTHONPATH", None)

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(env_dir / "bin" / "avoidctl"), *args],
            cwd=elsewhere,
            env=env,
            capture_output=True,
            text=True,
        )

    listed = cli("profiles", "list", "--json")
    assert listed.returncode == 0, listed.stderr
    default = next(row for row in json.loads(listed.stdout) if row["name"] == "default")
    assert Path(default["path"]).is_relative_to(site), default["path"]
    log = elsewhere / "log.csv"
    log.write_bytes((EXAMPLES / "friend_hand_stays.csv").read_bytes())
    replayed = cli("replay", "log.csv", "--json")
    assert replayed.returncode == 0, replayed.stderr
    assert json.loads(replayed.stdout)["avoidances"][0]["frame"] == 35
    shipped = list((site / "avoidctl" / "data" / "motions").glob("*.yaml"))
    assert {p.stem for p in shipped} >= {
        "slumping",
        "escape",
        "deep_breathing",
        "push_away",
        "jitter",
        "strike",
    }
