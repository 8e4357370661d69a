"""The two references the site generates, so that neither can drift from the code: every
command's --help as the typer app gives it, and every profile key from the profile's JSON
Schema (the very schema `avoidctl profiles schema` prints and validation uses)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

HELP_WIDTH = 78  # what --help wraps at on a terminal of 80 columns or more (click caps it)

# A key's unit is the last part of its name, as every key of a profile spells it.
UNITS = {
    "_cm_s": "cm/s",
    "_cm": "cm",
    "_s": "s",
    "_pct": "% of full speed",
    "_deg": "degrees",
    "_c": "°C",
    "_m": "m",
}
# Keys whose value has a unit their name cannot say.
UNITS_BY_KEY = {"b": "1/cm", "gain_per_s": "1/s"}


def cli_reference() -> str:
    """Markdown: every command and group of the app with its --help, in the order listed."""
    from typer.main import get_command

    from avoidctl.cli.app import app

    root = get_command(app)
    lines = [
        "# Command reference",
        "",
        "Generated from the typer app at each build of the site (`docs/gen/reference.py`):",
        "each section is what `avoidctl COMMAND --help` prints.",
        "",
    ]
    for path, command, context in _commands(root):
        name = " ".join(path)
        lines += [f"## `{name}`", "", "```text", command.get_help(context).rstrip(), "```", ""]
    return "\n".join(lines)


def _commands(
    command: Any, path: tuple[str, ...] = ("avoidctl",), parent: Any = None
) -> Iterator[tuple[tuple[str, ...], Any, Any]]:
    """(its words, the command, its context) for the command and every one under it; the
    context made as the command makes its own (its help option names included)."""
    context = command.make_context(
        path[-1],
        [],
        parent=parent,
        resilient_parsing=True,
        terminal_width=HELP_WIDTH,
        max_content_width=HELP_WIDTH,
    )
    yield path, command, context
    for name in getattr(command, "list_commands", lambda _: [])(context):
        sub = command.get_command(context, name)
        if sub is not None and not sub.hidden:
            yield from _commands(sub, (*path, name), context)


def profile_reference() -> str:
    """Markdown: one table row per profile key, with its unit, bounds, default and meaning."""
    from avoidctl.config.profile import profile_schema

    schema = profile_schema()
    lines = [
        "# Profile reference",
        "",
        "Generated from the profile's JSON Schema at each build of the site",
        "(`docs/gen/reference.py`; `avoidctl profiles schema` prints the schema itself).",
        "A key in **bold** is required. `NAME` stands for each of the four relationships",
        "(`stranger`, `acquaintance`, `friend`, `partner`), `D` for each Dominance (`low`,",
        "`medium`, `high`). The shipped `default` profile's own values are in",
        "`personalities/default.yaml` (`avoidctl profiles show default`).",
        "",
    ]
    sections: dict[str, list[str]] = {}
    for key, entry, required, section in _keys(schema, schema, "", None):
        rows = sections.setdefault(section, [])
        name = f"**`{key}`**" if required else f"`{key}`"
        rows.append(
            f"| {name} | {_type(schema, entry)} | {_unit(key)} | {_bounds(schema, entry)} "
            f"| {_default(entry)} | {_cell(entry.get('description', ''))} |"
        )
    for section, rows in sections.items():
        lines += [f"## {section}", ""] if section else []
        lines += [
            "| key | type | unit | bounds | default | meaning |",
            "| --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
        ]
    return "\n".join(lines)


# Sections whose keys repeat per relationship or Dominance: listed once, under NAME or D.
REPEATED = {
    "relationships": "NAME",
    "expression": "NAME",
    "motions": "D",
}
RELATIONSHIPS = ("stranger", "acquaintance", "friend", "partner")
DOMINANCES = ("low", "medium", "high")


def _keys(
    schema: dict[str, Any], node: dict[str, Any], prefix: str, section: str | None
) -> Iterator[tuple[str, dict[str, Any], bool, str]]:
    """(dotted key, its schema, required, its section's title) for every leaf key."""
    required = set(node.get("required", []))
    seen_repeated = False
    for name, entry in node.get("properties", {}).items():
        key = f"{prefix}{name}"
        parent = prefix.rstrip(".").rsplit(".", 1)[-1]
        if parent in REPEATED and name in (*RELATIONSHIPS, *DOMINANCES):
            if seen_repeated:
                continue
            seen_repeated = True
            key = f"{prefix}{REPEATED[parent]}"
        target = _section(schema, entry)
        if target is not None:
            title = f"`{key}`: {_cell(target.get('description', ''))}".rstrip(": ")
            yield from _keys(schema, target, f"{key}.", title if section is None else section)
        else:
            yield key, entry, name in required, section or "Top level"


def _section(schema: dict[str, Any], entry: dict[str, Any]) -> dict[str, Any] | None:
    """The object a key holds (its own keys listed under it), or None for a value."""
    for option in [entry, *entry.get("anyOf", [])]:
        target = _resolve(schema, option)
        if target.get("type") == "object" and "properties" in target:
            return target
    return None


def _resolve(schema: dict[str, Any], entry: dict[str, Any]) -> dict[str, Any]:
    ref = entry.get("$ref")
    if ref is None:
        return entry
    return dict(schema["$defs"][ref.rsplit("/", 1)[-1]])


def _type(schema: dict[str, Any], entry: dict[str, Any]) -> str:
    options = [_resolve(schema, option) for option in entry.get("anyOf", [entry])]
    words = []
    for option in options:
        if "enum" in option:
            words.append(" \\| ".join(f"`{value}`" for value in option["enum"]))
        elif option.get("type") == "array":
            items = option.get("prefixItems")
            words.append(f"list of {len(items)}" if items else "list")
        elif option.get("type") == "null":
            words.append("null")
        else:
            words.append(str(option.get("type", "")))
    return " or ".join(words)


def _unit(key: str) -> str:
    name = key.rsplit(".", 1)[-1]
    if name in UNITS_BY_KEY:
        return UNITS_BY_KEY[name]
    for suffix, unit in UNITS.items():
        if name.endswith(suffix):
            return unit
    return ""


def _bounds(schema: dict[str, Any], entry: dict[str, Any]) -> str:
    """An interval such as [0, 1) (each item's, for a list of numbers), or a string's rule."""
    for option in entry.get("anyOf", [entry]):
        option = _resolve(schema, option)
        each = ""
        if option.get("prefixItems"):
            option, each = option["prefixItems"][0], " each"
        if "prefixItems" in option:  # a list of pairs, such as joint limits
            return ""
        low = _end(option, "minimum", "[{}", "exclusiveMinimum", "({}", "(-∞")
        high = _end(option, "maximum", "{}]", "exclusiveMaximum", "{})", "∞)")
        if low != "(-∞" or high != "∞)":
            return f"{low}, {high}{each}"
        if "pattern" in option:
            return f"`{option['pattern']}`"
        if "minLength" in option:
            return "not empty"
    return ""


def _end(
    option: dict[str, Any], closed: str, closed_form: str, open_: str, open_form: str, none: str
) -> str:
    if closed in option:
        return closed_form.format(f"{option[closed]:g}")
    if open_ in option:
        return open_form.format(f"{option[open_]:g}")
    return none


def _default(entry: dict[str, Any]) -> str:
    if "default" not in entry:
        return "" if "anyOf" in entry else "—"
    value = entry["default"]
    if value is None:
        return "none"
    return f"`{json.dumps(value)}`"


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")
