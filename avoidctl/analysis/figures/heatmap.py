"""A sweep's metric over two swept values, as a heatmap."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

from avoidctl.analysis.figures.output import pyplot, save


def heatmap_figure(rows: list[dict[str, Any]], x_key: str, y_key: str, metric: str) -> Any:
    """A sweep's metric over two parameters (averaged over logs; blank where undefined)."""
    import numpy as np

    plt = pyplot()
    xs = sorted({float(r[x_key]) for r in rows})
    ys = sorted({float(r[y_key]) for r in rows})
    grid = np.full((len(ys), len(xs)), np.nan)
    cells: dict[tuple[float, float], list[float]] = {}
    for r in rows:
        if r[metric] is not None:
            cells.setdefault((float(r[x_key]), float(r[y_key])), []).append(float(r[metric]))
    for (x, y), values in cells.items():
        grid[ys.index(y), xs.index(x)] = sum(values) / len(values)
    fig, ax = plt.subplots(figsize=(8, 6), layout="constrained")
    mesh = ax.pcolormesh(cell_edges(xs), cell_edges(ys), np.ma.masked_invalid(grid), cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=metric.replace("_", " ") + " (blank: none)")
    ax.set(xlabel=x_key, ylabel=y_key, title=f"{metric.replace('_', ' ')} by {x_key} and {y_key}")
    if len(xs) <= MAX_TICKS:
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
    if len(ys) <= MAX_TICKS:
        ax.set_yticks(ys, [f"{y:g}" for y in ys])
    return fig


MAX_TICKS = 12  # more swept values than this, and matplotlib picks the ticks


def cell_edges(values: list[float]) -> list[float]:
    """Cell edges halfway between neighbouring swept values (as far again beyond the
    ends): each cell holds what is nearest its value, and evenly spaced values sit at
    the centres of their cells, under their ticks."""
    if len(values) == 1:
        half = abs(values[0]) * 0.05 or 0.5
        return [values[0] - half, values[0] + half]
    middles = [(a + b) / 2 for a, b in itertools.pairwise(values)]
    return [2 * values[0] - middles[0], *middles, 2 * values[-1] - middles[-1]]


def save_heatmap(
    out: Path, rows: list[dict[str, Any]], x_key: str, y_key: str, metric: str
) -> None:
    save(heatmap_figure(rows, x_key, y_key, metric), out)
