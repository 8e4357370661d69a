"""``avoidctl profiles new``: a copy of the shipped default profile, comments and all."""

from __future__ import annotations

import re
from pathlib import Path

from avoidctl.config import library
from avoidctl.errors import InputError, Problem


def new_profile(name: str, folder: Path, *, force: bool = False) -> Path:
    """Copy the shipped default profile as NAME.yaml, keeping its comments to guide edits."""
    name = name.removesuffix(".yaml").removesuffix(".yml")
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise InputError(Problem("use letters, digits, '-', '_' or '.' only", field="NAME"))
    target = folder / f"{name}.yaml"
    if target.exists() and not force:
        raise InputError(Problem("already exists (use --force to overwrite)", source=str(target)))
    text = (library.packaged_dir("personalities") / "default.yaml").read_text(encoding="utf-8")
    text = re.sub(r"^name: .*$", f"name: {name}", text, count=1, flags=re.MULTILINE)
    text = text.replace("$schema=./profile.schema.json", f"$schema={_schema_uri()}")
    folder.mkdir(parents=True, exist_ok=True)
    target.write_text(text, encoding="utf-8")
    return target


def _schema_uri() -> str:
    return (library.packaged_dir("personalities") / "profile.schema.json").resolve().as_uri()
