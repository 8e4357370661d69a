"""Writing values into a profile file while keeping the user's comments, key order and
formatting (ruamel.yaml round trip), and only when the result still validates."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from avoidctl.config.input_files import read_input
from avoidctl.config.pipeline import Setup, with_overrides
from avoidctl.config.profile import LoadedProfile, Profile
from avoidctl.config.yamlfile import parse_yaml, validate
from avoidctl.errors import InputError, Problem

Location = tuple[str | int, ...]


def _yaml() -> Any:
    from ruamel.yaml import YAML

    rt = YAML()
    rt.width = 4096
    rt.preserve_quotes = True
    rt.indent(mapping=2, sequence=4, offset=2)
    return rt


def edit_profile(path: Path, changes: list[tuple[Location, Any]]) -> str:
    """Set each location to its value; validate the new text like any profile (motions
    included); then replace the file atomically. Returns the new text."""
    rt = _yaml()
    try:
        data = rt.load(read_input(path, "yaml"))
        for loc, value in changes:
            node = data
            for part in loc[:-1]:
                node = node[part]
            tidy = int(value) if isinstance(value, float) and value.is_integer() else value
            node[loc[-1]] = tidy  # 10 rather than 10.0, as a person writes it
    except (KeyError, IndexError, TypeError) as exc:
        raise InputError(Problem(f"cannot edit: no {exc} in it", source=str(path))) from None
    buffer = io.StringIO()
    rt.dump(data, buffer)
    text = buffer.getvalue()
    doc = parse_yaml(text, str(path))
    try:
        profile = validate(Profile, doc)
        with_overrides(Setup(LoadedProfile(profile, path, doc), {}), [])
    except InputError as exc:
        raise InputError(
            [
                Problem(
                    "the edited profile would not validate; the file is left as it was",
                    source=str(path),
                ),
                *exc.problems,
            ]
        ) from None
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return text
