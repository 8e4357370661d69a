"""Output for people: rich tables for replay summaries and resolved profiles."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.motion import Motion
from avoidctl.config.pipeline import Pipeline

AVOIDANCES_SHOWN = 20  # a long log's thousands would bury the summary


def print_summary(
    console: Console, pipeline: Pipeline, summary: Summary, log: Path, out: Path | None
) -> None:
    params = pipeline.params
    # the summary's lines stay whole (soft_wrap): a script can grep them from a pipe
    console.print(
        f"[bold]{log}[/]: profile [cyan]{pipeline.setup.loaded.profile.name}[/], "
        f"relationship [cyan]{pipeline.relationship}[/], dominance [cyan]{pipeline.dominance}[/]  "
        f"(e_th {params.tolerance:g}, e_max {params.max_dislike:g}, "
        f"c {params.decay:g})",
        soft_wrap=True,
    )
    share = summary.phase_share()
    if not share["masked"]:
        del share["masked"]  # a phase only an audience brings about
    console.print(
        f"{summary.frames} frames, {summary.duration_s:.1f} s; max s {summary.max_s:.4g}; "
        + ", ".join(f"{phase} {100 * value:.1f}%" for phase, value in share.items()),
        soft_wrap=True,
    )
    if _masking(summary):
        console.print(
            f"felt {len(summary.felt)} avoidance{'s' * (len(summary.felt) != 1)}, shown "
            f"{len(summary.avoidances)}; {len(summary.masked)} held back behind the "
            "masked motion (audience)",
            soft_wrap=True,
        )
    if summary.end_strain:
        console.print(f"long-term strain at the end {summary.end_strain:.1f} s", soft_wrap=True)
    if summary.avoidances:
        table = Table("frame", "time s", "motion", "intensity", "s", title="avoidances")
        for a in summary.avoidances[:AVOIDANCES_SHOWN]:
            table.add_row(
                str(a.frame), f"{a.time_s:.2f}", a.motion, f"{a.intensity:.3f}", f"{a.s:.4g}"
            )
        console.print(table)
        more = len(summary.avoidances) - AVOIDANCES_SHOWN
        if more > 0:
            console.print(
                f"... and {more} more avoidances ({len(summary.avoidances)} in all): --json "
                "lists every one, and --out marks each in the frame CSV's event column",
                soft_wrap=True,
            )
    else:
        console.print(
            "no avoidance shown: the ones felt were held back before the audience"
            if summary.felt
            else "no avoidance: s never passed e_th"
        )
    if out is not None:
        console.print(f"frames written to {out}")


def print_profile(console: Console, data: dict[str, Any]) -> None:
    console.print(f"[bold]{data['name']}[/] ({data['path']})")
    if data["description"]:
        console.print(data["description"].strip())
    console.print(
        f"default relationship {data['relationship']}, dominance {data['dominance']}, "
        f"decay {data['decay']:g}, median window {data['median_window']}"
    )
    table = Table(
        "relationship",
        "closeness",
        "a",
        "b",
        "personal space cm",
        "e_th",
        "e_max",
        "decay",
        title="dislike",
    )
    for name, rel in data["relationships"].items():
        table.add_row(
            name,
            f"{rel['closeness']:.4g}",
            f"{rel['a']:.4g}",
            f"{rel['b']:.4g}",
            f"{rel['personal_space_cm']:g}",
            f"{rel['tolerance']:g}",
            f"{rel['max_dislike']:g}",
            f"{rel['decay']:g}",
        )
    console.print(table)
    motions = Table("dominance", "endurance", "avoidance", title="motions")
    for dominance, pair in data["motions"].items():
        motions.add_row(dominance, pair["endurance"], pair["avoidance"])
    console.print(motions)
    safety = data["safety"]
    console.print(
        f"safety: speed cap {safety['max_speed_pct']}%, "
        f"strike cap {safety['strike_max_speed_pct']}%, "
        f"max step {safety['max_step_deg']} deg/frame; neutral {list(data['robot']['neutral_deg'])}"
    )
    _print_future_work(console, data)


def _print_future_work(console: Console, data: dict[str, Any]) -> None:
    """The expression and long_term sections, one line each: on, or off."""
    ex, lt = data["expression"], data["long_term"]
    if ex["enabled"]:
        masks = ", ".join(
            f"{name} shows {ex[name]['shown']:g}, threshold x(1+{ex[name]['threshold_raise']:g}w), "
            f"masked by {ex[name]['masked_motion']}"
            for name in data["relationships"]
        )
        full, exponent = ex["audience_full"], ex["audience_exponent"]
        console.print(f"expression on (w = min(1, (A/{full})^{exponent:g})): {masks}")
    else:
        console.print("expression off: what is shown is what is felt, whoever watches")
    if lt["enabled"]:
        console.print(
            f"long_term on: strain above {lt['near_fraction']:g} e_th, half-life "
            f"{lt['half_life_s']:g} s; e_th_eff = e_th max({lt['floor']:g}, "
            f"1 - {lt['gain_per_s']:g} strain)"
        )
    else:
        console.print("long_term off: e_th stays as it is")


def print_motion(console: Console, motion: Motion, path: Path) -> None:
    console.print(
        f"[bold]{motion.name}[/] ({motion.kind.value}, {motion.duration_s:g} s nominal) {path}"
    )
    console.print(motion.description)
    details = [
        f"interpolation {motion.interpolation.value}",
        "absolute" if motion.absolute else "offsets from neutral",
    ]
    if motion.scales:
        details.append(
            f"intensity scales {motion.scales}, "
            f"tempo {motion.tempo_range[0]:g}-{motion.tempo_range[1]:g}"
        )
    if motion.speed_pct:
        details.append(f"speed {motion.speed_pct}")
    if motion.speed and motion.returns:
        details.append(f"speed {motion.speed.min}-{motion.speed.max}")
        details.append(f"returns to {motion.returns.to} in {motion.returns.duration_s:g} s")
    if motion.approaches_person:
        details.append("approaches the person (strike speed cap)")
    console.print(", ".join(details))
    table = Table("#", "t s", *(f"J{j}" for j in range(1, 7)), title="keyframes (deg)")
    for i, k in enumerate(motion.keyframes, 1):
        table.add_row(str(i), f"{k.t:g}", *(f"{x:g}" for x in k.joints))
    console.print(table)


def _masking(summary: Summary) -> bool:
    """An audience changed what was shown: felt and shown avoidances differ."""
    return bool(summary.masked) or len(summary.felt) != len(summary.avoidances)


def print_comparison(console: Console, rows: list[dict[str, Any]]) -> None:
    masked = any(r["felt_avoid_count"] != r["avoid_count"] or r["masked_count"] for r in rows)
    table = Table(
        "setting",
        "first avoidance (frame)",
        "at (s)",
        "avoidances",
        *(("felt", "masked") if masked else ()),
        "mean intensity",
        "endurance share",
        title="the same log under each setting",
    )
    for r in rows:
        first = "—" if r["first_avoid_frame"] is None else str(r["first_avoid_frame"])
        at = "—" if r["first_avoid_time_s"] is None else f"{r['first_avoid_time_s']:.2f}"
        mean = "—" if r["mean_intensity"] is None else f"{r['mean_intensity']:.3f}"
        table.add_row(
            r["setting"],
            first,
            at,
            str(r["avoid_count"]),
            *((str(r["felt_avoid_count"]), str(r["masked_count"])) if masked else ()),
            mean,
            f"{100 * r['endurance_share']:.1f}%",
        )
    console.print(table)
