"""Conventions users of typer/rich tools expect (issue 13's list, as far as it goes)."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import run_cli


@pytest.mark.parametrize("command", [[], ["replay"], ["profiles", "list"], ["calibrate", "sensor"]])
def test_dash_h_is_help(command: list[str]) -> None:
    short, long = run_cli(*command, "-h"), run_cli(*command, "--help")
    assert short.returncode == 0 and short.stdout == long.stdout
    assert short.stdout.startswith("Usage:")


def test_a_log_into_a_missing_folder_is_refused_as_out_is(tmp_path: Path) -> None:
    """--log, like --out, does not make up folders: a typo in a study's path is an error
    (it used to create /nonexistent/...); only the default runs/ is made on first use."""
    missing = tmp_path / "no" / "such" / "run.csv"
    result = run_cli("run", "--sim", "--duration", "1", "--log", str(missing), cwd=tmp_path)
    assert result.returncode == 2
    assert f"the folder {missing.parent} does not exist" in result.stderr
    assert not (tmp_path / "no").exists()
    result = run_cli("run", "--sim", "--duration", "1", "--no-live", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "runs").glob("*.csv"))) == 1
