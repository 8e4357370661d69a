"""``fit --plot``: observed against predicted first-avoidance times, one point per trial,
coloured by participant, with the identity line; beside it the loss over the two fitted
keys that matter most (those whose profile loss, the least loss over the other keys, varies
most on the coarse grid), or along the one key fitted."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from avoidctl.analysis.figures.heatmap import cell_edges
from avoidctl.analysis.figures.output import pyplot, save
from avoidctl.analysis.fit.table import misses

if TYPE_CHECKING:
    from avoidctl.analysis.fit.pooling import ParticipantFit
    from avoidctl.analysis.fit.search import Fit


def save_fit_figure(out: Path, fit: Fit, people: list[ParticipantFit]) -> None:
    plt = pyplot()
    fig, (times, surface) = plt.subplots(1, 2, figsize=(12, 5.2), layout="constrained")
    _times(times, fit, people)
    _surface(fig, surface, fit)
    save(fig, out)


def _times(ax: Any, fit: Fit, people: list[ParticipantFit]) -> None:
    """Trials where both avoided as points; the others on the "none" line of their side."""
    observed, predicted = fit.task.observed, fit.predicted
    if people:  # each participant's own fit
        for person in people:
            ax.scatter(person.observed, person.predicted, s=22, label=person.name)
        observed = np.concatenate([p.observed for p in people])
        predicted = np.concatenate([p.predicted for p in people])
        ax.legend(title="participant (own fit)", fontsize="small")
    else:
        names = [t.participant for t in fit.task.trials]
        for name in dict.fromkeys(names):
            mine = np.array([n == name for n in names])
            ax.scatter(observed[mine], predicted[mine], s=22, label=name or "trials")
        if len(set(names)) > 1:
            ax.legend(title="participant", fontsize="small")
    finite = np.concatenate([observed[~np.isnan(observed)], predicted[~np.isnan(predicted)]])
    top = float(finite.max()) * 1.1 if len(finite) else 1.0
    none = top * 1.05
    ax.plot([0, top], [0, top], color="grey", linewidth=1, linestyle="--")
    ax.scatter(
        np.nan_to_num(observed, nan=none)[np.isnan(predicted)],
        [none] * int(np.isnan(predicted).sum()),
        marker="x",
        color="black",
    )
    ax.scatter(
        [none] * int(np.isnan(observed).sum()),
        np.nan_to_num(predicted, nan=none)[np.isnan(observed)],
        marker="x",
        color="black",
    )
    ax.set(
        xlim=(0, none * 1.03),
        ylim=(0, none * 1.03),
        xlabel="observed first avoidance (s; x at the edge: none wanted)",
        ylabel="model's first avoidance (s; x at the edge: none)",
        title=f"{fit.task.relationship.value}: {len(observed)} trials, "
        f"{misses(predicted, observed)} missed",
    )


def _surface(fig: Any, ax: Any, fit: Fit) -> None:
    axes = fit.task.axes
    points, totals = fit.coarse.points, fit.coarse.totals / len(fit.task.trials)
    values = [np.unique(points[:, k]) for k in range(len(axes))]
    profiles = [
        np.array([totals[points[:, k] == v].min() for v in values[k]]) for k in range(len(axes))
    ]
    order = np.argsort([-(p.max() - p.min()) for p in profiles], kind="stable")
    if len(axes) == 1:
        x = [axes[0].value(float(u)) for u in values[0]]
        ax.plot(x, profiles[0], marker=".")
        ax.axvline(axes[0].value(float(fit.point[0])), color="red", linewidth=1)
        ax.set(xlabel=axes[0].key, ylabel="mean loss per trial (s²)", title="loss on the grid")
        return
    i, j = int(order[0]), int(order[1])
    grid = np.full((len(values[j]), len(values[i])), np.inf)
    for row, column, total in zip(
        np.searchsorted(values[j], points[:, j]),
        np.searchsorted(values[i], points[:, i]),
        totals,
        strict=True,
    ):
        grid[row, column] = min(grid[row, column], total)
    xs = [axes[i].value(float(u)) for u in values[i]]
    ys = [axes[j].value(float(u)) for u in values[j]]
    mesh = ax.pcolormesh(cell_edges(xs), cell_edges(ys), grid, cmap="viridis_r")
    others = "" if len(axes) == 2 else " (least over the other keys)"
    fig.colorbar(mesh, ax=ax, label=f"mean loss per trial (s²){others}")
    ax.plot(
        [axes[i].value(float(fit.point[i]))],
        [axes[j].value(float(fit.point[j]))],
        "r+",
        markersize=14,
    )
    ax.set(xlabel=axes[i].key, ylabel=axes[j].key, title="loss on the coarse grid; + the fit")
    if axes[i].geometric and axes[i].lo > 0:  # b is negative: its axis stays linear
        ax.set_xscale("log")
    if axes[j].geometric and axes[j].lo > 0:
        ax.set_yscale("log")
