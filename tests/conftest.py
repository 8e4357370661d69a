"""Shared helpers: the CLI as a real process, and the shipped default profile."""

from __future__ import annotations

import functools
import importlib.util
import itertools
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import cli_server
import numpy as np
import pytest
from hypothesis import settings

from avoidctl.config.pipeline import Pipeline, load
from avoidctl.devices.virtual.mycobot import VirtualMyCobot
from avoidctl.errors import InputError
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame, Params
from avoidctl.step.names import Dominance, RelationshipName
from avoidctl.step.stages import StepState

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
DEFAULT_PROFILE = REPO / "personalities" / "default.yaml"
AVOIDCTL = Path(sys.executable).with_name("avoidctl")  # the console script pip installed

# no timing assertions in the suite: Hypothesis's per-example deadline is one, and a busy
# machine (the suite runs on four workers) fails it for no fault of the code
settings.register_profile("suite", deadline=None)
settings.load_profile("suite")


cli_server.hide_packages()  # AVOIDCTL_TEST_HIDE: the suite as on a machine without them
MISSING_EXTRA = re.compile(r"needs the (\S+) package: pip install 'avoidctl\[(\w+)\]'")


def skip_for_missing_extra(said: str) -> None:
    """Skip the test, naming the extra, when ``said`` is avoidctl's line for a package of
    an optional extra and this machine lacks it."""
    missing = MISSING_EXTRA.search(said)
    if missing is not None and importlib.util.find_spec(missing.group(1)) is None:
        extra = missing.group(2)
        pytest.skip(f"needs the {extra} extra: pip install 'avoidctl[{extra}]'")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """A test calling avoidctl in this process skips as ``run_cli`` does."""
    try:
        return (yield)
    except InputError as exc:
        skip_for_missing_extra(str(exc))
        raise


def run_cli(
    *args: str,
    cwd: Path | None = None,
    stdin: str | None = None,
    environ: dict[str, str] | None = None,
    script: bool = False,
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m avoidctl ARGS`` as a user would, capturing its output: a process
    of its own, forked from one that has avoidctl imported (tests/cli_server.py), or a
    fresh interpreter with AVOIDCTL_TEST_FRESH=1. ``environ``: variables it has besides
    this one's; ``script``: run as the installed console script ``avoidctl`` is, under
    that program name (which shell completion goes by). A command that says it needs an
    optional extra this machine lacks skips the test, naming the extra (a test that
    hides a package from its own command to see that line still runs)."""
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1", **(environ or {})}
    env.setdefault("AVOIDCTL_CONFIG_DIR", str(cwd or REPO / ".no-config"))
    if os.environ.get("AVOIDCTL_TEST_FRESH") != "1":
        name = "avoidctl" if script else None
        done = cli_server.run(list(args), cwd, env, stdin, timeout=60, name=name)
    else:
        command = [str(AVOIDCTL)] if script else [sys.executable, "-m", "avoidctl"]
        done = subprocess.run(
            [*command, *args],
            cwd=cwd,
            env=env,
            input=stdin,
            capture_output=True,
            text=True,
            timeout=60,
        )
    skip_for_missing_extra(done.stderr)
    return done


def pipeline(
    relationship: str = "friend", dominance: str = "medium", overrides: list[str] | None = None
) -> Pipeline:
    """The default profile's pipeline (remembered: a Pipeline is frozen, and property
    tests ask for the same few hundreds of times)."""
    return _pipeline(relationship, dominance, tuple(overrides or ()))


@functools.lru_cache(maxsize=256)
def _pipeline(relationship: str, dominance: str, overrides: tuple[str, ...]) -> Pipeline:
    setup = load(str(DEFAULT_PROFILE), list(overrides))
    return Pipeline.build(setup, RelationshipName(relationship), Dominance(dominance))


def step_one(
    pipe: Pipeline, state: StepState, raw: float | None
) -> tuple[StepState, Frame, Command]:
    """One frame through the pipeline, as the live loop steps it."""
    state, frames, commands = pipe.advance(state, [raw])
    return state, frames.frame(0), commands.command(0)


def params(
    relationship: str = "friend", dominance: str = "medium", overrides: list[str] | None = None
) -> Params:
    return pipeline(relationship, dominance, overrides).params


_domains = itertools.count()


@pytest.fixture
def domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A ROS 2 domain of this test's own on the loopback: ids 1..199, apart for each
    xdist worker."""
    from avoidctl.devices.ros2.dds import LOOPBACK_URI

    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
    monkeypatch.setenv("CYCLONEDDS_URI", LOOPBACK_URI)
    return 1 + (worker * 40 + next(_domains)) % 199


@pytest.fixture
def arm() -> Iterator[VirtualMyCobot]:
    """A virtual myCobot 280 already at the neutral pose."""
    from harness import NEUTRAL

    with VirtualMyCobot(angles=NEUTRAL) as device:
        yield device


@pytest.fixture(autouse=True)
def _isolated_config(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No test reads or writes the real user's config or data directory."""
    monkeypatch.setenv("AVOIDCTL_CONFIG_DIR", str(tmp_path_factory.mktemp("config")))
    monkeypatch.setenv("AVOIDCTL_DATA_DIR", str(tmp_path_factory.mktemp("data")))


HORIZON = 300  # a still hand's s is at its fixed point long before (0.7**300 ~ 1e-47)
NEVER = math.inf  # the first avoidance of a hand that is never avoided: later than any


def first_avoidance(pipe: Pipeline, distance_cm: float) -> float:
    """The frame of the first avoidance for a hand held at ``distance_cm`` from the first
    frame on, or NEVER: a constant-distance log stepped as replay steps one, through the
    pipeline's ``Step.advance``."""
    _, frames, _ = pipe.advance(pipe.start(), [distance_cm] * HORIZON)
    fired = np.flatnonzero(frames.fired)
    if len(fired):
        return frames.first + int(fired[0])
    assert frames.s[-1] == frames.s[-2] <= pipe.params.tolerance, "s still moving: horizon"
    return NEVER
