"""``fit --write``: the fitted values into a profile file, its comments and layout kept
(through ``profile_edit``, which validates the result), with a comment above each block
changed naming the data and the date; a later fit replaces that comment, not piles on.
A changed value's own comment (``tolerance: 0.75  # the paper's value``) described the
value before: it is kept, saying which value that was."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from avoidctl.config.profile_edit import Location, edit_profile
from avoidctl.config.yamlfile import parse_yaml, read_text
from avoidctl.step.names import RelationshipName

NOTE = "# fitted by avoidctl fit"
WAS = "was {} before avoidctl fit;"  # before a changed value's own comment


def changes_for(
    data: Any, fitted: dict[str, float], relationship: RelationshipName
) -> list[tuple[Location, Any]]:
    """Where each fitted ``--set`` key goes in the file's data. A relationship the file
    gives by anchors keeps them, moved onto the fitted curve (n at each anchor's
    distance), so that no line of the file, nor its comment, is lost."""
    changes: list[tuple[Location, Any]] = []
    curve: dict[str, float] = {}
    for key, value in fitted.items():
        parts = key.split(".")
        if parts[0] in RelationshipName.__members__:
            parts = ["relationships", *parts]
        block = (
            data.get("relationships", {}).get(parts[1], {}) if parts[0] == "relationships" else {}
        )
        if len(parts) == 3 and parts[2] in ("a", "b") and "anchors" in block:
            curve[parts[2]] = value
        else:
            changes.append((tuple(parts), value))
    if curve:
        from avoidctl.config.relationship import Relationship

        name = relationship.value
        given = Relationship.model_validate(data["relationships"][name])
        a, b = given.curve()
        a, b = curve.get("a", a), curve.get("b", b)
        for i, anchor in enumerate(given.anchors or ()):
            n = a * math.exp(b * anchor.distance_cm)
            changes.append((("relationships", name, "anchors", i, "n"), n))
    return changes


def write_fit(path: Path, changes: list[tuple[Location, Any]], note: str) -> None:
    """Write the values, then the note (``NOTE`` + ``note``) above each block changed."""
    before = parse_yaml(read_text(path), str(path)).data
    text = edit_profile(path, changes)
    doc = parse_yaml(text, str(path))
    lines = text.splitlines(keepends=True)
    for loc, _ in changes:
        row = doc.line_of(loc)
        if row is not None:
            lines[row - 1] = _was(lines[row - 1], loc, before)
    blocks = {loc[:2] if loc[0] == "relationships" else loc[:1] for loc, _ in changes}
    rows = sorted({doc.line_of(block) or 1 for block in blocks}, reverse=True)
    for row in rows:  # from the bottom up, so that the lines above keep their numbers
        i = row - 1
        indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
        comment = f"{indent}{NOTE} {note}\n"
        if i > 0 and lines[i - 1].strip().startswith(NOTE):
            lines[i - 1] = comment
        else:
            lines.insert(i, comment)
    noted = "".join(lines)
    assert parse_yaml(noted, str(path)).data == doc.data, "a comment changed the profile"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(noted, encoding="utf-8")
    tmp.replace(path)


def _was(line: str, loc: Location, before: Any) -> str:
    """``key: new  # comment`` as ``key: new  # was OLD before avoidctl fit; comment``.
    A comment that says so already (an earlier fit) describes the value before that
    fit, and stays; so does a line that is not the key's own (a flow mapping's)."""
    head, mark, comment = line.partition(" #")
    if not mark or not head.strip().startswith(f"{loc[-1]}:") or "before avoidctl fit;" in line:
        return line
    old = before
    for part in loc:
        old = old[part]
    return f"{head}{mark} {WAS.format(old)}{comment}"
