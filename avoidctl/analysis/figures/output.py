"""Where every figure goes: matplotlib (from the ``plot`` extra) imported only when a
figure is drawn, and the file the user named checked before any work and written once
drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from avoidctl.errors import InputError, Problem, check_output_path, require_extra

FORMATS = (".png", ".svg", ".gif", ".pdf")


def pyplot() -> Any:
    require_extra("plot", "a figure")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def check_output(out: Path, option: str = "--out") -> None:
    """A figure file the user named: a known format, somewhere it can be written."""
    if out.suffix.lower() not in FORMATS:
        raise InputError(
            Problem(
                f"expected a file ending in {', '.join(FORMATS)}", field=option, source=str(out)
            )
        )
    check_output_path(out, option)


def save(fig: Any, out: Path) -> None:
    check_output(out)
    if out.suffix.lower() == ".gif":
        raise InputError(Problem("this figure is a still: use .png, .svg or .pdf", source=str(out)))
    fig.savefig(out, dpi=130)
    pyplot().close(fig)
