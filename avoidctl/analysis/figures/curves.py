"""The paper's Fig. 1 from a profile: the dislike curve of each relationship against
distance, with Hall's zones and the sensor's range."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from avoidctl.analysis.figures.output import pyplot
from avoidctl.step.names import HALL_ZONES_CM


def curves_figure(
    curves: list[tuple[str, float, float, float]],
    sensor: tuple[float, float],
    title: str,
    family: Sequence[tuple[float, float, float, float]] = (),
) -> Any:
    """The paper's Fig. 1: n = a*exp(b*d) against distance for each relationship, cut off
    at its personal space; Hall's zones shaded and named; the sensor's range marked.
    ``family``: (closeness, a, b, personal space) of blends between them, drawn thin and
    coloured by closeness."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 5), layout="constrained")
    far = 500.0
    shades = ("#f4d6d6", "#f7e7cf", "#e3efd9", "#dbe6f3")
    top = max(a for _, a, _, _ in curves) * 1.15
    for (zone, (start, end)), colour in zip(HALL_ZONES_CM.items(), shades, strict=True):
        ax.axvspan(start, min(end, far), color=colour, zorder=0)
        ax.text(
            (start + min(end, far)) / 2,
            top * 0.97,
            zone,
            ha="center",
            va="top",
            fontsize="small",
            color="0.3",
        )
    lo, hi = sensor
    for left, right in ((0.0, lo), (hi, far)):
        ax.axvspan(left, right, hatch="///", fill=False, edgecolor="0.55", linewidth=0, zorder=1)
    ax.axvline(lo, color="0.4", linewidth=1)
    ax.axvline(hi, color="0.4", linewidth=1)
    ax.text(
        (hi + far) / 2,
        top * 0.5,
        f"beyond the\nsensor's range\n({lo:g}-{hi:g} cm)",
        ha="center",
        va="center",
        fontsize="x-small",
        color="0.25",
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8},
    )
    xs = [i * 0.5 for i in range(int(far * 2) + 1)]
    shade = plt.get_cmap("viridis")
    for k, (closeness, a, b, personal) in enumerate(family):
        ys = [a * math.exp(b * x) if x < personal else 0.0 for x in xs]
        label = "in between, by closeness (dark: 0)" if k == 0 else "_family"
        ax.plot(xs, ys, color=shade(closeness), linewidth=0.7, alpha=0.8, label=label)
    colours = plt.get_cmap("tab10")
    for k, (name, a, b, personal) in enumerate(curves):
        ys = [a * math.exp(b * x) if x < personal else 0.0 for x in xs]
        ax.plot(xs, ys, color=colours(k), label=f"{name} (a={a:.3g}, b={b:.3g})")
        ax.axvline(personal, color=colours(k), linestyle=":", linewidth=1.2)
    ax.set(
        xlim=(0, far),
        ylim=(0, top),
        xlabel="distance $d$ (cm)",
        ylabel="momentary dislike $n$",
        title=title,
    )
    ax.legend(
        fontsize="small",
        loc="center right",
        title="dotted: personal space cut-off",
        title_fontsize="x-small",
    )
    return fig
