"""Fuzzing the loaders: whatever a user's file holds, the answer is a valid model or a
clear InputError (exit 2), never another exception and never a hang."""

from __future__ import annotations

import random
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avoidctl.config.motion import load_motion
from avoidctl.config.pipeline import load
from avoidctl.errors import InputError
from avoidctl.records.distance_log import read_distance_log
from conftest import DEFAULT_PROFILE, REPO, run_cli

NASTY = [
    "1e999",
    "-1e999",
    ".nan",
    ".inf",
    "-1",
    "0",
    "1e308",
    "99999999999999999999999",
    "[]",
    "{}",
    "[1, 2, 3, 4, 5, 6, 7]",
    "'text'",
    "null",
    "true",
    "!!python/object:os.system 'echo hi'",
    "!!binary aGVsbG8=",
    "&anchor 3",
    "*anchor",
    "!!set {a, b}",
    "[" * 60 + "]" * 60,
    "{a: {b: {c: {d: 1}}}}",
    "2001-12-14",
    "0x1F",
    "~",
    "|\n  block",
    "- item",
]
settings_ = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def mutate(text: str, rng: random.Random, edits: int) -> str:
    lines = text.splitlines()
    for _ in range(edits):
        i = rng.randrange(len(lines))
        roll = rng.random()
        if roll < 0.3:
            del lines[i]
        elif roll < 0.8 and ":" in lines[i]:
            key = lines[i].split(":", 1)[0]
            lines[i] = f"{key}: {rng.choice(NASTY)}"
        elif roll < 0.9:
            lines.insert(i, rng.choice(lines))
        else:
            lines[i] = " " * rng.randint(0, 6) + lines[i].lstrip()
    return "\n".join(lines) + "\n"


@settings_
@given(st.integers(min_value=0, max_value=2**32), st.integers(min_value=1, max_value=6))
def test_mutated_profiles_load_or_fail_clearly(tmp_path: Path, seed: int, edits: int) -> None:
    path = tmp_path / "fuzz.yaml"
    path.write_text(mutate(DEFAULT_PROFILE.read_text(), random.Random(seed), edits))
    try:
        load(str(path))
    except InputError as exc:
        assert exc.problems and all(str(p) for p in exc.problems)


@settings_
@given(
    st.integers(min_value=0, max_value=2**32),
    st.integers(min_value=1, max_value=4),
    st.sampled_from(["strike", "jitter", "escape", "deep_breathing"]),
)
def test_mutated_motions_load_or_fail_clearly(
    tmp_path: Path, seed: int, edits: int, name: str
) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        mutate((REPO / "motions" / f"{name}.yaml").read_text(), random.Random(seed), edits)
    )
    try:
        load_motion(str(path))
    except InputError as exc:
        assert exc.problems


def test_alias_bomb_is_quick_and_clear(tmp_path: Path) -> None:
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    path = tmp_path / "bomb.yaml"
    path.write_text(DEFAULT_PROFILE.read_text() + "\n".join(levels) + "\n")
    result = run_cli("profiles", "validate", str(path))
    assert result.returncode == 2 and "a0: unknown key" in result.stderr


def test_python_tags_are_refused_not_run(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    path = tmp_path / "evil.yaml"
    path.write_text(f"!!python/object/apply:os.system ['touch {marker}']\n")
    result = run_cli("profiles", "validate", str(path))
    assert result.returncode == 2 and "YAML" in result.stderr and not marker.exists()


@settings_
@given(st.binary(max_size=600))
def test_any_bytes_as_a_log_read_or_fail_clearly(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "log.csv"
    path.write_bytes(b"distance_cm,time_s\n" + data)
    try:
        readings = read_distance_log(path).readings
    except InputError as exc:
        assert str(path) in str(exc)
    else:
        assert all(r is None or r == r for r in readings)


def test_truncated_last_line_and_huge_fields(tmp_path: Path) -> None:
    truncated = tmp_path / "t.csv"
    truncated.write_text("time_s,distance_cm\n0.1,30\n0.2,3")  # no newline at the end
    assert read_distance_log(truncated).readings == [30.0, 3.0]
    huge = tmp_path / "h.csv"
    huge.write_text("distance_cm\n" + "9" * 200_000 + "\n")
    result = run_cli("replay", str(huge))
    assert result.returncode == 2 and "broken CSV" in result.stderr


def test_mapping_alias_bomb_is_quick_and_clear(tmp_path: Path) -> None:
    levels = ["m0: &m0 {a: 1, b: 2, c: 3, d: 4, e: 5, f: 6, g: 7, h: 8}"]
    keys = "abcdefgh"
    levels += [
        f"m{i}: &m{i} {{" + ", ".join(f"{k}: *m{i - 1}" for k in keys) + "}" for i in range(1, 10)
    ]
    path = tmp_path / "bomb.yaml"
    path.write_text(DEFAULT_PROFILE.read_text() + "\n".join(levels) + "\n")
    result = run_cli("profiles", "validate", str(path))
    assert result.returncode == 2 and "m0: unknown key" in result.stderr
