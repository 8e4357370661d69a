"""The layout is a contract: the layers import only downward (import-linter, with the
contracts in pyproject.toml), and no module grows past what a reader takes in at once."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from conftest import REPO

MAX_LINES = 400
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    """import-linter over the package in ``root``, with the contracts of ``root``."""
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--config", str(root / "pyproject.toml")],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_layers_import_only_downward() -> None:
    result = lint_imports(REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_a_step_module_importing_the_live_view_breaks_the_contract(tmp_path: Path) -> None:
    """The contract is not one that always passes: the step reaching up to the live view
    (through it, the devices and the user-error type) is named as broken."""
    shutil.copytree(REPO / "avoidctl", tmp_path / "avoidctl")
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    animate = tmp_path / "avoidctl" / "step" / "animate.py"
    animate.write_text(
        animate.read_text(encoding="utf-8") + "\nfrom avoidctl.live.liveview import View\n",
        encoding="utf-8",
    )
    result = lint_imports(tmp_path)
    assert result.returncode != 0
    assert "avoidctl.step.animate -> avoidctl.live.liveview" in result.stdout
    assert "BROKEN" in result.stdout


def test_no_module_is_longer_than_a_reader_takes_in() -> None:
    long = {
        str(path.relative_to(REPO)): count
        for path in (REPO / "avoidctl").rglob("*.py")
        if (count := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}
