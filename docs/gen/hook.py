"""The MkDocs hook that makes the site's generated parts at every build (`mkdocs build`,
`mkdocs serve`): the command reference from the typer app, the profile reference from the
profile's JSON Schema, the measured benchmarks from BENCHMARKS.md, and the figures from
real replays. A file is written only when its text changed, so `mkdocs serve` does not
rebuild for ever."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))

import figures
import reference

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent


def measurements() -> str:
    """BENCHMARKS.md as a page of the site (it lives at the top of the checkout)."""
    return (ROOT / "BENCHMARKS.md").read_text()


# The pages this hook writes (git ignores them; tests/test_doc_examples.py skips them).
GENERATED: dict[str, Callable[[], str]] = {
    "cli.md": reference.cli_reference,
    "profile-reference.md": reference.profile_reference,
    "measurements.md": measurements,
}


def on_pre_build(config: Any) -> None:
    for name, make in GENERATED.items():
        _write(DOCS / name, make())
    figures.draw_all()


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
