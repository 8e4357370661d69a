"""The suite on a machine without an optional extra: a test that needs it skips, naming
the extra to install, rather than failing (the README's test line installs them all).
Tried for real: the suite is run with matplotlib hidden (AVOIDCTL_TEST_HIDE), on a test
that draws in this process and one whose command draws."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import REPO

NEEDS_PLOT = [
    "tests/test_motion.py::test_preview_figure_has_joint_lines_and_stick_figures",
    "tests/test_analysis.py::test_replay_plot_cli",
]


def test_a_test_whose_extra_is_missing_skips_naming_it() -> None:
    env = {**os.environ, "AVOIDCTL_TEST_HIDE": "matplotlib"}
    command = [sys.executable, "-m", "pytest", "-rs", "-p", "no:cacheprovider"]
    done = subprocess.run(
        [*command, "-n", "0", *NEEDS_PLOT],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 skipped" in done.stdout and "failed" not in done.stdout
    assert done.stdout.count("needs the plot extra: pip install 'avoidctl[plot]'") == 1  # [2]
    shown = subprocess.run(
        [*command, "-n", "0", *NEEDS_PLOT],
        cwd=REPO, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert "2 passed" in shown.stdout, shown.stdout  # with matplotlib, both run
