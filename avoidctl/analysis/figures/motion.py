"""Motion previews a person can judge without the robot: joint angles over time, and the
arm seen from the side and from above at the keyframes, as a still or an animated GIF."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from avoidctl.analysis.figures.output import check_output, pyplot
from avoidctl.step.envelope import Command
from avoidctl.step.kinematics import joint_positions
from avoidctl.step.rate import FRAME_S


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
    images: list[Image.Image] = []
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
        # every frame in the first frame's 64 colours: only the arm and the cursor move, in
        # colours the first has (a palette found for each frame was most of the time, and
        # shifted a keyframe's orange to yellow in some frames)
        rgb = frame.convert("RGB")
        images.append(
            rgb.quantize(palette=images[0], dither=Image.Dither.NONE)
            if images
            else rgb.quantize(colors=64)
        )
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=round(1000 * FRAME_S), loop=0
    )
