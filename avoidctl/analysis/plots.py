"""Figures (matplotlib, from the ``plot`` extra): motion previews a person can judge
without the robot. matplotlib is imported only here, and only when a figure is drawn."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from avoidctl.errors import InputError, Problem, check_output_path
from avoidctl.step.envelope import Command
from avoidctl.step.kinematics import joint_positions
from avoidctl.step.names import HALL_ZONES_CM
from avoidctl.step.rate import FRAME_S

FORMATS = (".png", ".svg", ".gif", ".pdf")


def pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise InputError(
            "matplotlib is needed for figures: pip install 'avoidctl[plot]' "
            "(or pip install matplotlib)"
        ) from None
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


def _stick(ax: Any, target: tuple[float, ...], plane: tuple[int, int], **style: Any) -> Any:
    points = joint_positions(target)
    xs = [p[plane[0]] for p in points]
    ys = [p[plane[1]] for p in points]
    (line,) = ax.plot(xs, ys, marker="o", markersize=3, **style)
    return line


def motion_figure(
    title: str, commands: list[Command], keyframe_times_s: list[float], neutral: tuple[float, ...]
) -> Any:
    """Joint angles over time, and side and top views of the arm at the keyframes."""
    plt = pyplot()
    fig = plt.figure(figsize=(13, 4.6), layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=[1.4, 1, 1])
    angles, side, top = (fig.add_subplot(grid[0, i]) for i in range(3))
    times = [i * FRAME_S for i in range(len(commands))]
    for j in range(6):
        angles.plot(times, [c.target[j] for c in commands], label=f"J{j + 1}")
    for t in keyframe_times_s:
        angles.axvline(t, color="0.85", linewidth=0.8, zorder=0)
    angles.set(xlabel="time (s)", ylabel="joint angle (deg)", title="joint targets sent (10 fps)")
    angles.legend(ncols=3, fontsize="small", loc="best")
    angles.grid(alpha=0.3)
    picks = [min(round(t / FRAME_S), len(commands) - 1) for t in keyframe_times_s]
    for ax, plane, name in ((side, (0, 2), "side view (x-z)"), (top, (0, 1), "top view (x-y)")):
        _stick(ax, neutral, plane, color="0.6", linestyle="--", label="neutral")
        cmap = plt.get_cmap("viridis")
        for k, index in enumerate(picks):
            shade = cmap(k / max(len(picks) - 1, 1))
            _stick(
                ax, commands[index].target, plane, color=shade, label=f"t={index * FRAME_S:.1f} s"
            )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(title=name, xlabel="x (mm)", ylabel="z (mm)" if plane[1] == 2 else "y (mm)")
        ax.annotate(
            "sensor / person",
            xy=(1.0, 0.06),
            xycoords="axes fraction",
            xytext=(0.62, 0.06),
            ha="right",
            va="center",
            arrowprops={"arrowstyle": "->", "color": "tab:red"},
            color="tab:red",
        )
        ax.grid(alpha=0.3)
    top.legend(fontsize="x-small", loc="upper left")
    fig.suptitle(title)
    return fig


def save_motion_preview(
    out: Path,
    title: str,
    commands: list[Command],
    keyframe_times_s: list[float],
    neutral: tuple[float, ...],
) -> None:
    check_output(out)
    fig = motion_figure(title, commands, keyframe_times_s, neutral)
    if out.suffix.lower() == ".gif":
        _save_gif(fig, out, commands)
    else:
        fig.savefig(out, dpi=120)
    pyplot().close(fig)


def _save_gif(fig: Any, out: Path, commands: list[Command]) -> None:
    """Animate the arm: the static figure is drawn once, then only the moving arm and the
    time cursor are drawn over it for each frame (blitting), at the loop's 10 fps."""
    from PIL import Image

    angles, side, top = fig.axes[:3]
    cursor = angles.axvline(0, color="tab:red", animated=True)
    live = [
        _stick(side, commands[0].target, (0, 2), color="tab:red", linewidth=2.5, animated=True),
        _stick(top, commands[0].target, (0, 1), color="tab:red", linewidth=2.5, animated=True),
    ]
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for i, command in enumerate(commands):
        canvas.restore_region(background)
        points = joint_positions(command.target)
        for line, (a, b) in zip(live, ((0, 2), (0, 1)), strict=True):
            line.set_data([p[a] for p in points], [p[b] for p in points])
            line.axes.draw_artist(line)
        cursor.set_xdata([i * FRAME_S, i * FRAME_S])
        angles.draw_artist(cursor)
        width, height = canvas.get_width_height()
        frame = Image.frombuffer("RGBA", (width, height), bytes(canvas.buffer_rgba()))
        images.append(frame.convert("RGB").quantize(colors=64))
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=round(1000 * FRAME_S), loop=0
    )


# --- the paper's figures from logs and profiles ------------------------------------


@dataclass(frozen=True)
class Trace:
    """One replay's frames, as columns, for plotting."""

    label: str
    times_s: list[float]
    distance_cm: list[float]
    n: list[float]
    s: list[float]
    phases: list[str]
    intensity: list[float]
    tolerance: float
    max_dislike: float
    personal_space_cm: float
    avoidances: list[tuple[float, float, str, float]]  # time, s, motion, intensity
    felt_phases: list[str] = field(default_factory=list)  # as felt (phases: as shown)
    strain: list[float] = field(default_factory=list)
    tolerance_eff: list[float] = field(default_factory=list)
    tolerance_public: list[float] = field(default_factory=list)  # raised by an audience


def dislike_figure(trace: Trace, title: str) -> Any:
    """The paper's Fig. 2 from a log: distance, n_t and s_t over time, e_th and e_max,
    endurance shaded by its intensity, each avoidance marked with motion and intensity."""
    from avoidctl.analysis.plots_layers import (
        draw_masking,
        draw_public_threshold,
        draw_strain,
        strained,
    )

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
    import math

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


def save(fig: Any, out: Path) -> None:
    check_output(out)
    if out.suffix.lower() == ".gif":
        raise InputError(Problem("this figure is a still: use .png, .svg or .pdf", source=str(out)))
    fig.savefig(out, dpi=130)
    pyplot().close(fig)


def save_heatmap(
    out: Path, rows: list[dict[str, Any]], x_key: str, y_key: str, metric: str
) -> None:
    save(heatmap_figure(rows, x_key, y_key, metric), out)
