"""The site's figures, each drawn by avoidctl itself from a real replay: the paper's Fig. 1
(`profiles curves`), its Fig. 2 from the shipped example log, and its worked examples, a
hand held still at 10, 20 and 30 cm, replayed under the default profile. Each is written
only when its bytes changed, so a build that changes nothing leaves the files alone."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
IMAGES = ROOT / "docs" / "img"
HELD_S = 3.0  # long enough for every worked example to cross, or to saturate


@dataclass(frozen=True)
class Figure:
    name: str  # docs/img/NAME.png
    args: tuple[str, ...]  # avoidctl's arguments; {out} is the figure's file
    held_cm: float | None = None  # a log of a hand held still at this distance


FIGURES = (
    Figure("fig1-curves", ("profiles", "curves", "default", "--out", "{out}")),
    Figure(
        "fig2-friend-hand-stays",
        ("replay", "{examples}/friend_hand_stays.csv", "-r", "friend", "-d", "high"),
    ),
    Figure("friend-30cm", ("replay", "{log}", "-r", "friend", "-d", "high"), 30),
    Figure("friend-10cm", ("replay", "{log}", "-r", "friend", "-d", "high"), 10),
    Figure("acquaintance-30cm", ("replay", "{log}", "-r", "acquaintance", "-d", "medium"), 30),
    Figure("acquaintance-20cm", ("replay", "{log}", "-r", "acquaintance", "-d", "medium"), 20),
    Figure("acquaintance-10cm", ("replay", "{log}", "-r", "acquaintance", "-d", "low"), 10),
)


def held_log(path: Path, distance_cm: float) -> None:
    """A distance log of a hand held still from the first frame, as the paper's examples."""
    frames = int(HELD_S * 10)
    path.write_text("distance_cm\n" + f"{distance_cm:g}\n" * frames)


def draw_all() -> list[Path]:
    """Draw every figure (all in one avoidctl process: matplotlib is imported once) into a
    scratch folder, then copy those that changed; returns them."""
    IMAGES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        command = [sys.executable, __file__, "--draw-in", str(work)]
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        changed = []
        for figure in FIGURES:
            target = IMAGES / f"{figure.name}.png"
            if _replace((work / target.name).read_bytes(), target):
                changed.append(target)
    return changed


def _draw_in(work: Path) -> None:
    """Each figure as its avoidctl command draws it, run in this process from `work` (so a
    figure's title names its log as a user's would, with no scratch path)."""
    from avoidctl.cli.app import app

    os.chdir(work)
    for figure in FIGURES:
        log = ""
        if figure.held_cm is not None:
            log = f"hand-held-{figure.held_cm:g}cm.csv"
            held_log(work / log, figure.held_cm)
        out = f"{figure.name}.png"
        args = [arg.format(out=out, log=log, examples=ROOT / "examples") for arg in figure.args]
        args += ["--plot", out] if args[0] == "replay" else []
        try:
            app(args=args, standalone_mode=False)
        except Exception as exc:
            raise SystemExit(f"figure {figure.name}: avoidctl {' '.join(args)}: {exc}") from exc


def _replace(data: bytes, target: Path) -> bool:
    if target.exists() and target.read_bytes() == data:
        return False
    target.write_bytes(data)
    return True


if __name__ == "__main__":
    if sys.argv[1:2] == ["--draw-in"]:
        _draw_in(Path(sys.argv[2]))
    else:
        for path in draw_all():
            print(f"wrote {path.relative_to(ROOT)}")
