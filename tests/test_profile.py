"""Profiles: the shipped default, overrides, the schema, and every kind of bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from avoidctl.config.profile import load_profile, profile_schema
from avoidctl.errors import InputError
from conftest import DEFAULT_PROFILE, EXAMPLES, REPO, run_cli

DEFAULT_TEXT = DEFAULT_PROFILE.read_text()


def edited(tmp_path: Path, old: str, new: str, name: str = "bad.yaml") -> Path:
    assert old in DEFAULT_TEXT, old
    path = tmp_path / name
    path.write_text(DEFAULT_TEXT.replace(old, new, 1))
    return path


def line_of(path: Path, text: str, after: str = "") -> int:
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if after in line)
    return next(i for i, line in enumerate(lines[start:], start + 1) if text in line)


BAD_CASES = [
    # (old text, new text, line marker, expected words)
    (
        "    tolerance: 0.75 ",
        "    tolernace: 0.75 ",
        "tolernace",
        ["relationships.friend.tolernace", "unknown key"],
    ),
    ("decay: 0.7   ", "decay: fast  ", "decay: fast", ["decay", "number"]),
    ("decay: 0.7   ", "decay: 1.0   ", "decay: 1.0", ["decay", "less than 1"]),
    ("decay: 0.7   ", "decay: -0.1  ", "decay: -0.1", ["decay", "greater than or equal to 0"]),
    (
        "    max_dislike: 3.0",
        "    max_dislike: 0.5",
        "max_dislike: 0.5",
        ["friend.max_dislike", "greater than tolerance"],
    ),
    (
        "    tolerance: 0.75 ",
        "    tolerance: .nan ",
        "tolerance: .nan",
        ["friend.tolerance", "finite"],
    ),
    (
        "    tolerance: 0.75 ",
        "    tolerance: 1e999 ",
        "tolerance: 1e999",
        ["friend.tolerance", "finite"],
    ),
    (
        "    tolerance: 0.75 ",
        "    tolerance: -1 ",
        "tolerance: -1",
        ["friend.tolerance", "greater than or equal to 0.000000001"],
    ),
    (
        "dominance: medium ",
        "dominance: bossy  ",
        "dominance: bossy",
        ["dominance", "'low', 'medium' or 'high'"],
    ),
    (
        "relationship: friend ",
        "relationship: boss   ",
        "relationship: boss",
        ["relationship", "'friend'"],
    ),
    (
        "  high: {endurance: jitter,",
        "  high: {endurance: jiter,",
        "jiter",
        ["motions.high.endurance", "no motion file jiter.yaml"],
    ),
    (
        "      - {distance_cm: 10, n: 0.4}",
        "      - {distance_cm: 10, n: 0.1}",
        "  friend:>anchors:",
        ["relationships.friend.anchors", "nearer anchor"],
    ),
    (
        "  stranger:\n    anchors:",
        "  stranger:\n    b: 0.1\n    anchors:",
        "b: 0.1",
        ["stranger.b", "less than 0"],
    ),
    ("decay: 0.7   ", "decay: [0.7  ", "clamp:", ["YAML", "flow sequence started at line 12"]),
    (
        "decay: 0.7   ",
        "decay: !!python/object:os.system 0.7 ",
        "!!python",
        ["YAML", "python/object"],
    ),
    ("decay: 0.7   ", "decay: 0.7\ndecay: 0.8  ", "decay: 0.8", ["duplicate key 'decay'"]),
]


@pytest.mark.parametrize(
    ("old", "new", "marker", "words"), BAD_CASES, ids=[c[2] for c in BAD_CASES]
)
def test_bad_profile_named_with_file_line_field(
    tmp_path: Path, old: str, new: str, marker: str, words: list[str]
) -> None:
    path = edited(tmp_path, old, new)
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--profile", str(path))
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    after, _, marker = marker.rpartition(">")
    assert f"{path}:{line_of(path, marker, after)}:" in result.stderr, result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


def test_missing_required_key(tmp_path: Path) -> None:
    path = edited(tmp_path, "    personal_space_cm: 76 ", "    # personal space removed ")
    with pytest.raises(InputError) as err:
        load_profile(str(path))
    assert "relationships.friend.personal_space_cm: required key is missing" in str(err.value)


def test_validate_reports_each_file(tmp_path: Path) -> None:
    bad = edited(tmp_path, "decay: 0.7   ", "decay: 2     ")
    result = run_cli("profiles", "validate", str(DEFAULT_PROFILE), str(bad))
    assert result.returncode == 2
    assert f"{DEFAULT_PROFILE}: ok" in result.stdout
    assert f"{bad}:{line_of(bad, 'decay: 2')}: decay:" in result.stderr


def test_missing_profile_file_and_unknown_name() -> None:
    result = run_cli("profiles", "show", "nosuch/profile.yaml")
    assert result.returncode == 2 and "nosuch/profile.yaml: file not found" in result.stderr
    result = run_cli("profiles", "show", "nosuch")
    assert (
        result.returncode == 2
        and "no profile named 'nosuch'" in result.stderr
        and "default" in result.stderr
    )


def test_unknown_relationship_or_dominance_option() -> None:
    for option, value in (("--relationship", "boss"), ("--dominance", "huge")):
        result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), option, value)
        assert (
            result.returncode == 2 and value in result.stderr and "Traceback" not in result.stderr
        )


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("friend.tolernace=1", ["relationships.friend.tolernace", "unknown key"]),
        ("decay=1.5", ["decay", "less than 1"]),
        ("friend.tolerance=abc", ["friend.tolerance", "number"]),
        ("friend.max_dislike=0.1", ["max_dislike", "greater than tolerance"]),
        ("nonsense", ["expected KEY=VALUE"]),
        ("decay.x=1", ["'decay' is not a section"]),
    ],
)
def test_bad_override(override: str, words: list[str]) -> None:
    result = run_cli("replay", str(EXAMPLES / "friend_hand_stays.csv"), "--set", override)
    assert result.returncode == 2, result.stderr
    for word in words:
        assert word in result.stderr


def test_override_b_of_anchored_relationship_keeps_fitted_a() -> None:
    base = json.loads(run_cli("profiles", "show", "--json").stdout)["relationships"]["friend"]
    result = run_cli("profiles", "show", "--json", "--set", "friend.b=-0.03")
    friend = json.loads(result.stdout)["relationships"]["friend"]
    assert friend["b"] == -0.03 and friend["a"] == base["a"]


def test_show_json_resolves_anchors_and_safety() -> None:
    data = json.loads(run_cli("profiles", "show", "default", "--json").stdout)
    friend = data["relationships"]["friend"]
    assert friend["a"] * 2.718281828459045 ** (friend["b"] * 30) == pytest.approx(0.25)
    assert friend["a"] * 2.718281828459045 ** (friend["b"] * 10) == pytest.approx(0.4)
    assert set(friend) >= {"a", "b", "personal_space_cm", "tolerance", "max_dislike", "decay"}
    assert data["safety"]["max_step_deg"] > 0 and data["safety"]["strike_max_speed_pct"] == 50


def test_every_number_in_default_has_a_comment() -> None:
    for number, line in enumerate(DEFAULT_TEXT.splitlines(), 1):
        if re.search(r":\s*-?\d", line) or re.match(r"\s*- \[", line):
            if re.match(r"\s*- \[", line):  # joint limit rows are explained by the block comment
                continue
            assert "#" in line, f"default.yaml:{number} has a number with no comment: {line}"


def test_shipped_schema_is_current() -> None:
    shipped = json.loads((REPO / "personalities" / "profile.schema.json").read_text())
    assert shipped == profile_schema()
    assert DEFAULT_TEXT.startswith("# yaml-language-server: $schema=./profile.schema.json")
    assert json.loads(run_cli("profiles", "schema").stdout) == shipped


def test_profiles_list_and_lookup_order(tmp_path: Path) -> None:
    local = tmp_path / "personalities"
    result = run_cli("profiles", "new", "shy", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (local / "shy.yaml").read_text().startswith("# yaml-language-server: $schema=file://")
    rows = json.loads(run_cli("profiles", "list", "--json", cwd=tmp_path).stdout)
    by_name = {row["name"]: row for row in rows}
    assert by_name["shy"]["path"] == str(local / "shy.yaml")
    assert by_name["default"]["description"].startswith("The paper's robot")
    # the local copy validates and is found by name
    shown = json.loads(run_cli("profiles", "show", "shy", "--json", cwd=tmp_path).stdout)
    assert shown["name"] == "shy" and shown["path"] == str(local / "shy.yaml")
    # a local default.yaml wins over the shipped one
    (local / "default.yaml").write_text(DEFAULT_TEXT.replace("decay: 0.7 ", "decay: 0.6 ", 1))
    shown = json.loads(run_cli("profiles", "show", "default", "--json", cwd=tmp_path).stdout)
    assert shown["decay"] == 0.6
    again = run_cli("profiles", "new", "shy", cwd=tmp_path)
    assert again.returncode == 2 and "already exists" in again.stderr


def test_help_does_not_import_heavy_modules() -> None:
    code = (
        "import sys\nsys.argv = ['avoidctl', '--help']\nfrom avoidctl.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "heavy = ('pymycobot', 'numpy', 'matplotlib', 'pydantic', 'serial', 'dask',"
        " 'distributed')\n"
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_typo_suggests_the_key_it_resembles(tmp_path: Path) -> None:
    path = edited(tmp_path, "    tolerance: 0.75 ", "    tolernace: 0.75 ")
    with pytest.raises(InputError) as err:
        load_profile(str(path))
    assert [str(p) for p in err.value.problems] == [
        f"{path}:{line_of(path, 'tolernace')}: relationships.friend.tolernace: "
        "unknown key (did you mean 'tolerance'?)"
    ]


def test_override_errors_name_the_override_not_the_file() -> None:
    result = run_cli(
        "replay", str(EXAMPLES / "friend_hand_stays.csv"), "--set", "friend.tolerance=5"
    )
    assert result.returncode == 2
    assert "--set friend.tolerance=5: relationships.friend.max_dislike: " in result.stderr
    assert "e_th = 5" in result.stderr and "default.yaml" not in result.stderr


def test_neutral_outside_limits_points_at_the_robot_section(tmp_path: Path) -> None:
    path = edited(
        tmp_path, "neutral_deg: [0, -10, -50, -30, 0, 0]", "neutral_deg: [0, -10, -50, -30, 0, 175]"
    )
    result = run_cli("profiles", "validate", str(path))
    assert result.returncode == 2
    robot_line = next(
        i for i, line in enumerate(path.read_text().splitlines(), 1) if line.startswith("robot:")
    )
    assert f"{path}:{robot_line}: robot: " in result.stderr
    assert "neutral_deg J6 = 175 is outside the joint limits [-170, 170]" in result.stderr


def test_new_profile_name_may_end_in_yaml(tmp_path: Path) -> None:
    assert run_cli("profiles", "new", "shy.yaml", cwd=tmp_path).returncode == 0
    assert (tmp_path / "personalities" / "shy.yaml").is_file()


def test_version() -> None:
    result = run_cli("--version")
    assert result.returncode == 0 and result.stdout.startswith("avoidctl 0.")


def test_a_motion_file_given_as_a_profile_and_the_reverse() -> None:
    motion = REPO / "motions" / "strike.yaml"
    result = run_cli("profiles", "validate", str(motion))
    assert result.returncode == 2 and "this is a motion file, not a profile" in result.stderr
    result = run_cli("motions", "validate", str(DEFAULT_PROFILE))
    assert result.returncode == 2 and "this is a profile, not a motion file" in result.stderr
