"""The outputs a change that should change no behaviour must leave byte for byte.

    python bench/reference_outputs.py inputs DIR      # once: runs, a study, trials tables
    python bench/reference_outputs.py outputs DIR OUT # every command's output, into OUT
    diff -r OUT_BEFORE OUT_AFTER                      # nothing: the same bytes

``inputs`` makes what cannot be made twice alike (a live run on the virtual devices and a
simulated study have real clocks in them), so it is made once and both the code before
and the code after a change read the same files. ``outputs`` runs each command of
``COMMANDS`` in a fresh copy of the inputs, and keeps its standard output, standard error,
exit status and every file it wrote. Messages that hold a path hold the copy's, which is
the same folder name each time.
"""

from __future__ import annotations

import random
import shutil
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WALK = "friend_hand_stays.csv"
GLITCHES = "approach_retreat_glitches.csv"
RUN_SECONDS = "6"

COMMANDS: dict[str, str] = {  # each split at its spaces
    "replay-json": "replay WALK -r friend --json",
    "replay-table": "replay WALK -r acquaintance -d low",
    "replay-out": "replay GLITCHES -r friend -d high --out frames.csv",
    "replay-set": "replay WALK -r 0.5 --set friend.approach_gain=0.5 --json",
    "replay-audience": "replay WALK -r friend --audience 2 --set expression.enabled=true --out "
    "masked.csv --json",
    "replay-plot": "replay WALK -r friend --plot fig2.png",
    "replay-compare": "replay WALK --compare relationship --json",
    "replay-compare-table": "replay GLITCHES --compare dominance",
    "replay-compare-audience": "replay WALK --compare audience -r friend",
    "replay-compare-profiles": "replay WALK --compare-profiles default --json",
    "replay-run": "replay run.csv --json",
    "replay-run-out": "replay run.csv --out again.csv",
    "replay-run-table": "replay run.csv",
    "replay-run-override": "replay run.csv -r stranger --set decay=0.8",
    "replay-run-ignore": "replay run.csv --ignore-sidecar -r friend --json",
    "replay-run-torn-sidecar": "replay torn.csv",
    "replay-bad-log": "replay bad.csv",
    "sweep": "sweep WALK GLITCHES -r friend --param friend.tolerance=0.5:1.5:0.25 --param "
    "decay=0.6,0.7,0.8",
    "sweep-json": "sweep WALK --param closeness=0:1:0.25 --json",
    "sweep-out": "sweep WALK -r friend --param friend.b=-0.09,-0.07 -o s.csv",
    "fit": "fit trials.csv --params tolerance,decay -r friend --bootstrap 40 --grid 400 --json",
    "fit-table": "fit trials.csv --params tolerance -r friend --bootstrap 40",
    "fit-participants": "fit trials.csv --params tolerance -r friend --bootstrap 40 --grid 200 "
    "--per-participant --json",
    "fit-write": "fit trials.csv --params tolerance -r friend --bootstrap 40 --write mine.yaml",
    "fit-study": "fit --study pilot -r friend --params tolerance --json",
    "study-status": "study status pilot",
    "study-export": "study export pilot --out trials-out.csv",
    "study-export-frames": "study export pilot --out t.csv --frames f.parquet",
    "study-plan": "study plan pilot -n 6 --json",
    "export-mcap": "export run.csv --format mcap --out run.mcap",
    "export-csv": "export frames-of-run.csv --format csv --out run-out.csv",
    "profiles-show": "profiles show default",
    "profiles-show-json": "profiles show default --json",
    "motions-show": "motions show strike",
    "motions-preview": "motions preview push_away --out push.png",
    "profiles-curves": "profiles curves --out curves.png",
    "sweep-plot": "sweep WALK -r friend --param friend.tolerance=0.5:1.5:0.25 --param "
    "decay=0.6,0.7,0.8 --plot heat.png",
    "replay-compare-plot": "replay GLITCHES --compare relationship --plot compare.png",
    "fit-plot": "fit trials.csv --params tolerance,decay -r friend --bootstrap 40 --grid 400 "
    "--plot fit.png",
    "study-export-plot": "study export pilot --out t.csv --plot study.png",
    "calibrate-csv": "calibrate sensor --from-csv stations.csv --out cal.json --json",
    "calibrate-ir": "calibrate sensor --ir --from-csv volts.csv --json",
    "replay-calibrated": "replay WALK -r friend --calibration cal-given.json --json",
}


def _words(command: str) -> list[str]:
    """A command of ``COMMANDS`` as its arguments, the example logs named in full."""
    names = {"WALK": WALK, "GLITCHES": GLITCHES}
    return [names.get(word, word) for word in command.split()]


def avoidctl(args: list[str], cwd: Path) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-m", "avoidctl", *args], cwd=cwd, capture_output=True, timeout=600
    )


def make_inputs(folder: Path) -> None:
    """Two runs on the virtual devices, a two-participant study, a trials table."""
    folder.mkdir(parents=True)
    for name in (WALK, GLITCHES):
        shutil.copy(EXAMPLES / name, folder / name)
    run = ["run", "--sim", "--no-live", "--duration", RUN_SECONDS, "-r", "friend"]
    for log, extra in (("run.csv", ["-d", "high"]), ("torn.csv", ["--set", "decay=0.75"])):
        done = avoidctl([*run, *extra, "--log", log], folder)
        if done.returncode != 0:
            raise SystemExit(done.stderr.decode())
    sidecar = folder / "torn.run.json"
    sidecar.write_bytes(sidecar.read_bytes()[:-40])
    shutil.copy(folder / "run.csv", folder / "frames-of-run.csv")
    shutil.copy(EXAMPLES.parent / "personalities" / "default.yaml", folder / "mine.yaml")
    (folder / "bad.csv").write_text("time_s,distance_cm\n0.0,30\n0.1,thirty\n", encoding="utf-8")
    for args in (["study", "new", "pilot"], *(_participant(p) for p in ("P01", "P02"))):
        done = avoidctl(args, folder)
        if done.returncode != 0:
            raise SystemExit(done.stderr.decode())
    (folder / "stations.csv").write_text(
        "true_cm,raw_cm\n"
        + "".join(f"{d},{d * 1.02 + 0.4 + k * 0.1}\n" for d in (10, 30, 60, 120) for k in range(3)),
        encoding="utf-8",
    )
    (folder / "volts.csv").write_text(
        "true_cm,volts\n" + "".join(f"{d},{27.0 * d**-1.1:.4f}\n" for d in (10, 20, 40, 80)),
        encoding="utf-8",
    )
    done = avoidctl(
        ["calibrate", "sensor", "--from-csv", "stations.csv", "--out", "cal-given.json"], folder
    )
    if done.returncode != 0:
        raise SystemExit(done.stderr.decode())
    rng = random.Random(7)
    rows = []
    for i in range(12):
        near = rng.uniform(8, 30)
        way = [round(120 - 40 * 0.1 * k, 1) for k in range(int((120 - near) / 4))]
        distances = [400.0] * 3 + way + [round(near, 1)] * 25 + [400.0] * 3
        name = f"trial-{i:02d}.csv"
        (folder / name).write_text("distance_cm\n" + "\n".join(map(repr, distances)) + "\n")
        observed = "" if i % 5 == 4 else f"{(len(way) + 3) / 10 + rng.uniform(0.2, 1.2):.2f}"
        rows.append(f"{name},{observed},{'AB'[i % 2]}")
    (folder / "trials.csv").write_text(
        "log,observed_avoid_s,participant\n" + "\n".join(rows) + "\n", encoding="utf-8"
    )


def _participant(name: str) -> list[str]:
    return ["study", "run", "pilot", "-P", name, "--sim", "--yes", "--no-live"]


def make_outputs(inputs: Path, out: Path) -> None:
    """Each command in a fresh copy of the inputs, at the same path every time."""
    work = inputs.parent / "reference-work"
    out.mkdir(parents=True)
    for name, args in COMMANDS.items():
        shutil.rmtree(work, ignore_errors=True)
        shutil.copytree(inputs, work)
        before = {p for p in work.rglob("*") if p.is_file()}
        done = avoidctl(_words(args), work)
        kept = out / name
        kept.mkdir()
        (kept / "stdout").write_bytes(done.stdout)
        (kept / "stderr").write_bytes(done.stderr)
        (kept / "status").write_text(f"{done.returncode}\n")
        for path in sorted(p for p in work.rglob("*") if p.is_file()):
            if path not in before or _changed(path, inputs / path.relative_to(work)):
                target = kept / "files" / path.relative_to(work)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(path, target)
        print(f"{name}: exit {done.returncode}")
    shutil.rmtree(work, ignore_errors=True)


def _changed(path: Path, original: Path) -> bool:
    return not original.exists() or original.read_bytes() != path.read_bytes()


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "inputs":
        make_inputs(Path(sys.argv[2]).absolute())
    elif len(sys.argv) == 4 and sys.argv[1] == "outputs":
        make_outputs(Path(sys.argv[2]).absolute(), Path(sys.argv[3]).absolute())
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main()
