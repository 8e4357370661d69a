"""The paper's Fig. 2 from a log (distance, n_t and s_t over time, with e_th, e_max and
each avoidance), and the s_t of one log under several settings overlaid."""

from __future__ import annotations

from typing import Any

from avoidctl.analysis.figures.layers import (
    draw_masking,
    draw_public_threshold,
    draw_strain,
    strained,
)
from avoidctl.analysis.figures.output import pyplot
from avoidctl.analysis.figures.trace import Trace
from avoidctl.step.rate import FRAME_S


def dislike_figure(trace: Trace, title: str) -> Any:
    """The paper's Fig. 2 from a log: distance, n_t and s_t over time, e_th and e_max,
    endurance shaded by its intensity, each avoidance marked with motion and intensity."""
    plt = pyplot()
    rows = 4 if strained(trace) else 3
    fig, (ax_d, ax_n, ax_s, *ax_strain) = plt.subplots(
        rows, 1, sharex=True, figsize=(11, 2.5 * rows), layout="constrained"
    )
    t = trace.times_s
    ax_d.plot(t, trace.distance_cm, color="tab:blue", label="distance $d_t$")
    ax_d.axhline(trace.personal_space_cm, color="tab:blue", linestyle=":", label="personal space")
    ax_d.set(ylabel="distance (cm)", ylim=(0, max(max(trace.distance_cm, default=1) * 1.05, 10)))
    ax_d.legend(loc="upper right", fontsize="small")
    ax_n.plot(t, trace.n, color="tab:purple", label="momentary dislike $n_t$")
    ax_n.set(ylabel="$n_t$")
    ax_n.legend(loc="upper right", fontsize="small")
    top = max(max(trace.s, default=0.0), trace.max_dislike, *trace.tolerance_public) * 1.15
    if any(p == "endurance" for p in trace.phases):
        import numpy as np

        shade = np.ma.masked_array(
            [
                [
                    i if p == "endurance" else 0.0
                    for p, i in zip(trace.phases, trace.intensity, strict=True)
                ]
            ],
            mask=[[p != "endurance" for p in trace.phases]],
        )
        edges = [*t, t[-1] + FRAME_S] if t else [0.0]
        mesh = ax_s.pcolormesh(edges, [0, top], shade, cmap="Oranges", vmin=0, vmax=1, alpha=0.45)
        fig.colorbar(mesh, ax=ax_s, pad=0.01, label="endurance intensity $s_t/e_{th}$")
    if any(p == "avoidance" for p in trace.phases):
        import numpy as np

        playing = np.ma.masked_array(
            [[1.0 for _ in trace.phases]], mask=[[p != "avoidance" for p in trace.phases]]
        )
        edges = [*t, t[-1] + FRAME_S]
        ax_s.pcolormesh(edges, [0, top], playing, cmap="Reds", vmin=0, vmax=4, alpha=0.35)
        from matplotlib.patches import Patch

        ax_s.add_artist(
            ax_s.legend(
                handles=[Patch(color="#fbd0c0", label="avoidance playing")],
                loc="upper right",
                fontsize="small",
            )
        )
    draw_masking(ax_s, trace, top)
    draw_public_threshold(ax_s, trace)
    ax_s.plot(t, trace.s, color="black", label="accumulated dislike $s_t$")
    ax_s.axhline(trace.tolerance, color="tab:orange", linestyle="--", label="$e_{th}$ (tolerance)")
    ax_s.axhline(trace.max_dislike, color="tab:red", linestyle="--", label="$e_{max}$")
    if trace.avoidances:
        xs = [a[0] for a in trace.avoidances]
        ys = [a[1] for a in trace.avoidances]
        ax_s.plot(
            xs, ys, linestyle="none", marker="v", color="tab:red", markersize=9, label="avoidance"
        )
        for k, (x, y, motion, intensity) in enumerate(trace.avoidances):
            ax_s.annotate(
                f"{motion.replace('_', ' ')} {intensity:.2f}",
                (x, y),
                xytext=(0, 10 + 11 * (k % 3)),
                textcoords="offset points",
                ha="center",
                fontsize="x-small",
                color="tab:red",
            )
    ax_s.set(ylabel="$s_t$", xlabel="time (s)", ylim=(0, top))
    if ax_strain:
        draw_strain(ax_strain[0], ax_s, trace)
    ax_s.legend(loc="upper left", fontsize="small")
    fig.suptitle(title)
    return fig


def compare_figure(traces: list[Trace], title: str) -> Any:
    """s_t of the same log under several settings, overlaid, each with its e_th."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(11, 4.5), layout="constrained")
    colours = plt.get_cmap("tab10")
    for k, trace in enumerate(traces):
        colour = colours(k % 10)
        ax.plot(trace.times_s, trace.s, color=colour, label=f"{trace.label}: $s_t$")
        ax.axhline(trace.tolerance, color=colour, linestyle=":", linewidth=1)
        if trace.avoidances:
            ax.plot(
                [a[0] for a in trace.avoidances],
                [a[1] for a in trace.avoidances],
                linestyle="none",
                marker="v",
                color=colour,
            )
    ax.set(
        xlabel="time (s)", ylabel="accumulated dislike $s_t$ (dotted: each $e_{th}$)", title=title
    )
    ax.legend(fontsize="small", loc="upper left")
    ax.grid(alpha=0.3)
    return fig
