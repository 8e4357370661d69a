"""Where profiles and motions are found: the working folder, the user's, the package's.

A name is looked up in ``./personalities`` (or ``./motions``), then in the user's config
directory, then among the files shipped with avoidctl, so a copy edited in a study folder
wins over the installed default without touching it.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

Kind = Literal["personalities", "motions", "examples"]

_PACKAGE = Path(__file__).resolve().parent.parent


def config_dir() -> Path:
    """The user's avoidctl config directory (``AVOIDCTL_CONFIG_DIR`` overrides it)."""
    override = os.environ.get("AVOIDCTL_CONFIG_DIR")
    if override:
        return Path(override)
    import typer

    return Path(typer.get_app_dir("avoidctl"))


def data_dir() -> Path:
    """The user's avoidctl data folder, for what runs keep (``AVOIDCTL_DATA_DIR``
    overrides it)."""
    return _user_dir("AVOIDCTL_DATA_DIR", "user_data_dir")


def cache_dir() -> Path:
    """The user's avoidctl cache folder, for what can be made again, such as firmware
    builds (``AVOIDCTL_CACHE_DIR`` overrides it)."""
    return _user_dir("AVOIDCTL_CACHE_DIR", "user_cache_dir")


def _user_dir(variable: str, kind: str) -> Path:
    override = os.environ.get(variable)
    if override:
        return Path(override)
    import platformdirs

    return Path(getattr(platformdirs, kind)("avoidctl"))


def packaged_dir(kind: Kind) -> Path:
    """The shipped files: inside the wheel, or at the top of a source checkout."""
    in_wheel = _PACKAGE / "data" / kind
    return in_wheel if in_wheel.is_dir() else _PACKAGE.parent / kind


def search_dirs(kind: Kind) -> list[Path]:
    return [Path.cwd() / kind, config_dir() / kind, packaged_dir(kind)]


@dataclass(frozen=True, slots=True)
class Entry:
    name: str
    path: Path


def entries(kind: Kind) -> list[Entry]:
    """Every YAML file of that kind by name, the first folder in the search order winning."""
    found: dict[str, Entry] = {}
    for folder in search_dirs(kind):
        if folder.is_dir():
            for path in sorted(folder.glob("*.yaml")):
                found.setdefault(path.stem, Entry(path.stem, path))
    return sorted(found.values(), key=lambda e: e.name)


def find(kind: Kind, name: str) -> Path | None:
    """The file for a name, or None when no folder has it."""
    for folder in search_dirs(kind):
        path = folder / f"{name}.yaml"
        if path.is_file():
            return path
    return None


def looks_like_path(text: str) -> bool:
    return os.sep in text or "/" in text or text.endswith((".yaml", ".yml"))


def resolve(kind: Kind, name_or_path: str, option: str) -> Path:
    """A path as given, or a name looked up in the search folders; an unknown name is the
    user's error, listing where we looked and what there is."""
    if looks_like_path(name_or_path) or Path(name_or_path).is_file():
        return Path(name_or_path)
    found = find(kind, name_or_path)
    if found is None:
        from avoidctl.errors import InputError, Problem

        known = [e.name for e in entries(kind)]
        looked = ", ".join(str(d) for d in search_dirs(kind))
        what = "profile" if kind == "personalities" else kind.removesuffix("s")
        close = difflib.get_close_matches(name_or_path, known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(
            Problem(
                f"no {what} named {name_or_path!r} (looked in {looked}); available: "
                f"{', '.join(known) or 'none'}{hint}",
                field=option,
            )
        )
    return found
