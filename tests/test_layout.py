"""The layout is a contract: the layers import only downward and the capabilities of
analysis only where they must (import-linter, with the contracts in pyproject.toml), no
module imports itself through others, and none grows past what a reader takes in at once."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from conftest import REPO

MAX_LINES = 400
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


# Every import counts, those inside functions and under TYPE_CHECKING too: a cycle hidden in
# a function is still two modules that cannot be read, or changed, one without the other.
CYCLES = """
import grimp
graph = grimp.build_graph("avoidctl", cache_dir=None)
for importer in sorted(graph.modules):
    for imported in sorted(graph.find_modules_directly_imported_by(importer)):
        back = graph.find_shortest_chain(importer=imported, imported=importer)
        if back:
            print(" -> ".join((importer, *back)))
"""


def import_cycles(root: Path) -> list[str]:
    """Each import of a module that leads back to it, as the chain round."""
    done = subprocess.run(
        [sys.executable, "-c", CYCLES],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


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


def test_no_module_imports_itself_through_others() -> None:
    assert import_cycles(REPO) == []


def test_an_import_that_closes_a_circle_is_named(tmp_path: Path) -> None:
    """The check finds a cycle, here one import inside a function: the curve reaching for
    the envelope, which is built on curves."""
    shutil.copytree(REPO / "avoidctl", tmp_path / "avoidctl")
    curve = tmp_path / "avoidctl" / "step" / "curve.py"
    curve.write_text(
        curve.read_text(encoding="utf-8")
        + "\n\ndef _envelope() -> object:\n    from avoidctl.step import envelope\n\n"
        "    return envelope\n",
        encoding="utf-8",
    )
    cycles = import_cycles(tmp_path)
    assert "avoidctl.step.curve -> avoidctl.step.envelope -> avoidctl.step.curve" in cycles


def test_analysis_holds_capabilities_not_prefixed_modules() -> None:
    """Each capability is a sub-package: no module directly in analysis/ but its
    docstring, and every sub-package says what it does."""
    analysis = REPO / "avoidctl" / "analysis"
    assert sorted(p.name for p in analysis.glob("*.py")) == ["__init__.py"]
    packages = sorted(p.parent.name for p in analysis.glob("*/__init__.py"))
    assert packages == ["export", "figures", "fit", "replay", "study", "sweep"]
    for name in packages:
        assert (analysis / name / "__init__.py").read_text(encoding="utf-8").startswith('"""')


def test_no_module_is_longer_than_a_reader_takes_in() -> None:
    long = {
        str(path.relative_to(REPO)): count
        for path in (REPO / "avoidctl").rglob("*.py")
        if (count := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}
