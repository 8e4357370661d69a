"""The study chain as a user runs it, no person needed: `study new` -> `study run
--participants P01-P04 --sim --sim-participant ...` -> `study export --out trials.csv
--events events.csv` ->
`fit trials.csv --params tolerance --reaction 0.3 --json` gives back the simulated
participant's tolerance, its interval holding it, from a bootstrap over the four
participants (real `python -m avoidctl` processes, the virtual devices, real time)."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

SIMULATED = "tolerance=0.9,decay=0.75,reaction_s=0.3,noise_s=0.05"


def avoidctl(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """One command, waited for as long as a loaded machine needs (a trial runs in real
    time, and the fit replays every trial)."""
    return subprocess.run(
        [sys.executable, "-m", "avoidctl", *args],
        cwd=cwd,
        env={**os.environ, "AVOIDCTL_CONFIG_DIR": str(cwd / "config"), "NO_COLOR": "1"},
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_the_readme_chain_recovers_the_simulated_tolerance(tmp_path: Path) -> None:
    """The study: the template's two friend conditions (the fit is of one relationship),
    the robot's decay the participant's (a constant not fitted must be the one the
    participant has, or it biases the one fitted), and each trial ending 2 s after the
    robot first avoids, which is after the participant, more tolerant, marks: eight trials
    of about 5 s. The participant marks 0.3 s after its own robot would avoid; the fit is
    told that reaction time, as a researcher measures it apart."""
    made = avoidctl("study", "new", "pilot", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    study = tmp_path / "pilot" / "study.yaml"
    text = study.read_text()
    friends = "\n".join(line for line in text.splitlines() if "acquaintance-" not in line)
    design = friends.replace('# set: ["median_window=3"]', 'set: ["friend.decay=0.75"]')
    design = design.replace("# settle_s: 3", "settle_s: 2")
    assert design.count("name: friend-") == 2 and "settle_s: 2" in design
    assert 'set: ["friend.decay=0.75"]' in design
    study.write_text(design + "\n")
    ran = avoidctl(
        "study", "run", "pilot", "--participants", "P01-P04", "--sim", "--yes", "--no-live",
        "--sim-participant", SIMULATED, cwd=tmp_path,
    )  # fmt: skip
    assert ran.returncode == 0, ran.stderr
    exported = avoidctl(
        "study", "export", "pilot", "--out", "trials.csv", "--events", "events.csv", cwd=tmp_path
    )
    assert exported.returncode == 0, exported.stderr
    with (tmp_path / "events.csv").open(newline="") as handle:
        marks = [row for row in csv.DictReader(handle) if row["kind"] == "mark"]
    assert len(marks) == 8 and {m["participant"] for m in marks} == {"P01", "P02", "P03", "P04"}
    fitted = avoidctl(
        "fit", "trials.csv", "--params", "tolerance", "--reaction", "0.3", "--json", cwd=tmp_path
    )
    assert fitted.returncode == 0, fitted.stderr
    out = json.loads(fitted.stdout)
    tolerance = out["params"]["tolerance"]
    lo, hi = tolerance["ci"]
    assert abs(tolerance["value"] - 0.9) < 0.05 and lo <= 0.9 <= hi, tolerance
    assert tolerance["determined"], tolerance
    assert (out["trials"], out["participants"], out["reaction_s"]) == (8, 4, 0.3), out
    assert (tolerance["trials"], tolerance["participants"]) == (8, 4)
    assert out["interval"].startswith("bootstrap over participants (each with all their trials)")
    assert "left out" not in fitted.stderr, "every trial marked, within its time"
