"""What the Future Work adds to the paper's Fig. 2: where the public face hid what was
felt (honne and tatemae) and the raised threshold it showed avoidances at, and the
long-term strain with the tolerance it lowered.
Called by ``dislike.dislike_figure``, with matplotlib already imported."""

from __future__ import annotations

from typing import Any

from avoidctl.analysis.figures.trace import Trace
from avoidctl.step.rate import FRAME_S


def strained(trace: Trace) -> bool:
    """The trace has long-term strain to draw (``long_term`` on, and some strain)."""
    return any(trace.strain)


def draw_masking(ax: Any, trace: Trace, top: float) -> None:
    """Where the masked motion played (an avoidance held back before an audience), and,
    hatched, every frame where what was shown differs from what was felt."""
    if not trace.felt_phases:
        return
    differ = [f != p for f, p in zip(trace.felt_phases, trace.phases, strict=True)]
    if not any(differ):
        return
    from matplotlib.patches import Patch

    t = [*trace.times_s, trace.times_s[-1] + FRAME_S]
    masked = [p == "masked" for p in trace.phases]
    band = {"step": "post", "linewidth": 0}
    ax.fill_between(t, 0, top, where=[*masked, False], color="tab:purple", alpha=0.25, **band)
    ax.fill_between(
        t, 0, top, where=[*differ, False], hatch="///", facecolor="none", edgecolor="0.45", **band
    )
    handles = [
        Patch(facecolor="tab:purple", alpha=0.25, label="masked motion playing"),
        Patch(facecolor="none", edgecolor="0.45", hatch="///", label="shown differs from felt"),
    ]
    ax.add_artist(ax.legend(handles=handles, loc="center right", fontsize="small"))


def draw_public_threshold(ax_s: Any, trace: Trace) -> None:
    """The threshold an avoidance must pass to be shown, raised by the audience (an
    avoidance felt under it is masked): drawn when an audience raised it."""
    if not trace.tolerance_public:
        return
    ax_s.step(
        trace.times_s,
        trace.tolerance_public,
        where="post",
        color="tab:purple",
        linestyle="-.",
        linewidth=1,
        label="public $e_{th}$ (raised by the audience)",
    )


def draw_strain(ax_strain: Any, ax_s: Any, trace: Trace) -> None:
    """The strain in its own panel, and e_th_eff, the tolerance it lowers, under s."""
    t = trace.times_s
    ax_s.step(
        t,
        trace.tolerance_eff,
        where="post",
        color="tab:brown",
        linewidth=1,
        label="$e_{th,eff}$ (lowered by strain)",
    )
    ax_strain.plot(t, trace.strain, color="tab:brown", label="long-term strain")
    ax_strain.set(ylabel="strain (s near $e_{th}$)", xlabel="time (s)")
    ax_strain.legend(loc="upper left", fontsize="small")
