"""The codebook beside each table ``study export`` writes (``TABLE.codebook.json`` and a
short ``TABLE.codebook.md``): every column with its meaning, unit and type, the
questionnaire's items with their anchors, the event kinds and the end-reason codes. The
columns are those the table is written under (``trial_columns``, ``EVENT_COLUMNS``), so
that no column is written without its entry, nor described without being written."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from avoidctl.analysis.study.export import Export, item_columns
from avoidctl.config.study import Item, LoadedStudy
from avoidctl.config.study_codebook import (
    END_REASONS,
    EVENT_KINDS,
    FIGURES,
    KEYS,
    LOG,
    SETTINGS,
    Column,
    Kind,
)
from avoidctl.records.frame_log import whole_output

# a --set key's unit, by how profile keys end
UNITS = {"_cm": "cm", "_s": "s", "_cm_s": "cm/s", "_pct": "%", "_deg": "deg", "_c": "degC"}


def codebook_paths(table: Path) -> tuple[Path, Path]:
    """``trials.csv`` -> ``trials.codebook.json``, ``trials.codebook.md``."""
    return table.with_suffix(".codebook.json"), table.with_suffix(".codebook.md")


def trial_columns(loaded: LoadedStudy, export: Export) -> list[Column]:
    """The trials table's columns: the trial's keys and settings, one per ``--set`` key
    any trial ran with, its figures, each questionnaire item, and its log."""
    items = {item.id: item for item in loaded.study.questionnaire.items}
    return [
        *KEYS,
        *SETTINGS,
        *(_set_column(key, by, export) for key, by in export.set_keys.items()),
        *FIGURES,
        *(_item_column(items[name]) for name in item_columns(loaded)),
        LOG,
    ]


def _set_column(key: str, by: list[str], export: Export) -> Column:
    values = [row[key] for row in export.trials if row.get(key) is not None]
    unit = next(
        (u for end, u in sorted(UNITS.items(), key=lambda e: -len(e[0])) if key.endswith(end)), None
    )
    return Column(
        key,
        _kind(values),
        unit,
        f"the profile's {key} as the trial ran with it: set by {' and '.join(by)} "
        "where that applied, else the profile's own value (from the trial's sidecar)",
    )


def _kind(values: list[Any]) -> Kind:
    if values and all(isinstance(v, bool) for v in values):
        return "boolean"
    if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "integer"
    if values and all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return "number"
    return "string"


def _item_column(item: Item) -> Column:
    kinds: dict[str, Kind] = {"likert": "integer", "number": "number", "text": "string"}
    kind = kinds[item.kind]
    unit = f"1-{item.points}" if item.kind == "likert" else None
    return Column(item.id, kind, unit, f"questionnaire item: {item.text}")


def codebook(
    loaded: LoadedStudy, table: Path, columns: list[Column], *, events: bool
) -> dict[str, Any]:
    """The codebook of one table as JSON: its columns; for the trials table the items,
    for the events table the kinds; the end-reason codes for both."""
    book: dict[str, Any] = {
        "table": table.name,
        "study": loaded.study.title,
        "columns": [asdict(column) for column in columns],
    }
    if events:
        book["event_kinds"] = EVENT_KINDS
    else:
        book["items"] = [_item(item, loaded) for item in loaded.study.questionnaire.items]
    book["end_reasons"] = END_REASONS
    return book


def _item(item: Item, loaded: LoadedStudy) -> dict[str, Any]:
    asked = "after each trial" if item in loaded.study.questionnaire.after_trial else "at the end"
    out: dict[str, Any] = {"id": item.id, "text": item.text, "kind": item.kind, "asked": asked}
    if item.kind == "likert":
        low, high = item.anchors or (None, None)
        out |= {"points": item.points, "anchors": {"1": low, str(item.points): high}}
    if item.kind == "number":
        out |= {"min": item.min, "max": item.max}
    return out | ({"source": item.source} if item.source else {})


def markdown(book: dict[str, Any]) -> str:
    """The codebook as a short Markdown page: what the JSON says, to read."""
    lines = [
        f"# Codebook of {book['table']} ({book['study']})",
        "",
        "| column | type | unit | meaning |",
    ]
    lines.append("| --- | --- | --- | --- |")
    for column in book["columns"]:
        lines.append(
            f"| `{column['name']}` | {column['type']} | {column['unit'] or ''} "
            f"| {_md(column['meaning'])} |"
        )
    if book.get("items"):
        lines += ["", "## Questionnaire items", ""]
        for item in book["items"]:
            anchors = item.get("anchors")
            scale = (
                f" (1 = {anchors['1']} ... {item['points']} = {anchors[str(item['points'])]})"
                if anchors and anchors["1"]
                else ""
            )
            lines.append(
                f"- `{item['id']}` ({item['kind']}, {item['asked']}): {_md(item['text'])}{scale}"
            )
    if book.get("event_kinds"):
        lines += ["", "## Event kinds", ""]
        lines += [f"- `{kind}`: {prose}" for kind, prose in book["event_kinds"].items()]
    lines += ["", "## End reasons", ""]
    lines += [f"- `{code}`: {prose}" for code, prose in book["end_reasons"].items()]
    return "\n".join(lines) + "\n"


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write_codebook(book: dict[str, Any], table: Path) -> tuple[Path, Path]:
    """The codebook beside its table, JSON and Markdown, each written whole and renamed."""
    paths = codebook_paths(table)
    texts = (json.dumps(book, indent=2) + "\n", markdown(book))
    for path, text in zip(paths, texts, strict=True):
        with whole_output(path) as handle:
            handle.write(text.encode())
    return paths
