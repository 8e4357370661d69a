"""``--set KEY=VALUE``: one profile value changed for one run, on the profile's raw data
before it is validated, so an override is checked exactly as the file would be."""

from __future__ import annotations

import difflib
import functools
from typing import Any

from avoidctl.config.profile import Profile
from avoidctl.config.relationship import Relationship
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import RelationshipName


def apply_overrides(data: Any, overrides: list[str]) -> dict[str, Any]:
    """A copy of the raw profile data with each ``KEY=VALUE`` set.

    ``friend.tolerance`` is short for ``relationships.friend.tolerance``. The value is read
    as YAML (so ``0.9``, ``true`` and ``[1, 2]`` mean what they look like). Setting ``a`` or
    ``b`` of a relationship given by anchors replaces the anchors with the fitted pair.
    """
    if not isinstance(data, dict):
        raise InputError("the profile is not a mapping; cannot apply --set")
    out: dict[str, Any] = dict(data)  # sections are copied on the way down, as they change
    for item in overrides:
        key, value = _split_override(item)
        _check_first_key(key.split(".")[0], item)
        parts = full_key(key).split(".")
        node: dict[str, Any] = out
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = {}
            if not isinstance(child, dict):
                raise InputError(Problem(f"{part!r} is not a section", field=f"--set {item}"))
            node[part] = dict(child)  # a copy: the profile's own data stays as it was read
            node = node[part]
        if parts[:1] == ["relationships"] and parts[-1] in ("a", "b") and "anchors" in node:
            _anchors_to_ab(node, item)
        node[parts[-1]] = value
    return out


def full_key(key: str) -> str:
    """The key as the profile spells it: ``friend.tolerance`` is
    ``relationships.friend.tolerance`` (two spellings of one key are one key)."""
    first = key.split(".")[0]
    return f"relationships.{key}" if first in RelationshipName.__members__ else key


def _check_first_key(first: str, item: str) -> None:
    """The key starts with a profile section or a relationship's name (its shorthand); any
    other start is named with the closest of those (``freind.tolerance``: 'friend')."""
    known = [*RelationshipName.__members__, *Profile.model_fields]
    if first in known:
        return
    close = difflib.get_close_matches(first, known, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}?" if close else "check its spelling"
    raise InputError(Problem(f"unknown key ({hint})", source=f"--set {item}", field=first))


@functools.lru_cache(maxsize=4096)
def _split_override(item: str) -> tuple[str, Any]:
    """(key, value read as YAML); remembered, as a sweep sets each of its values thousands
    of times (the value is never changed in place: sections are copied, values replaced)."""
    import yaml

    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise InputError(
            Problem("expected KEY=VALUE, e.g. friend.tolerance=0.9", field=f"--set {item}")
        )
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def _anchors_to_ab(node: dict[str, Any], item: str) -> None:
    try:
        rel = Relationship.model_validate(
            {**node, "personal_space_cm": 1, "tolerance": 1, "max_dislike": 2}
        )
    except Exception:
        raise InputError(
            Problem("the anchors of this relationship are invalid", field=f"--set {item}")
        ) from None
    node["a"], node["b"] = rel.curve()
    del node["anchors"]
