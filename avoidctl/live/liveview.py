"""What a person watching a run sees: a rich live panel on a terminal, plain lines else."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from avoidctl.config.calibration import describe
from avoidctl.devices.sensor import LineStats
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame, Params, Phase


@dataclass(frozen=True, slots=True)
class Snapshot:
    time_s: float
    frame: Frame
    command: Command
    params: Params
    hz: float
    worst_ms: float
    overruns: int
    sensor: LineStats
    status: str
    calibration: Mapping[str, Any] | None = None  # the run's, as its sidecar records it
    audience: int = 0  # how many people watch (keys 0-9 set it)
    typing: str = ""  # the experimenter's note being typed (avoidctl.live.keys)
    stale: str = ""  # how long the sensor has sent no reading, once it is stale


class View(Protocol):
    def show(self, snap: Snapshot) -> None: ...
    def message(self, text: str) -> None: ...
    def close(self) -> None: ...


def _s_bar(s: float, e_th: float, e_max: float, width: int = 40) -> str:
    """s as a bar on a scale to e_max, with | at e_th and ] at e_max."""
    top = e_max * 1.1
    fill = min(width, round(width * s / top))
    th = min(width - 1, round(width * e_th / top))
    mx = min(width - 1, round(width * e_max / top))
    cells = ["█" if i < fill else "·" for i in range(width)]
    cells[th] = "|"
    cells[mx] = "]"
    return "".join(cells)


class LiveView:
    """A rich Live panel redrawn every frame."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.live import Live

        self.console = Console()
        self._live = Live(console=self.console, auto_refresh=False, transient=False)
        self._live.start()
        self._messages: list[str] = []

    def message(self, text: str) -> None:
        self._messages = [*self._messages[-3:], text]

    def show(self, snap: Snapshot) -> None:
        from rich.panel import Panel
        from rich.table import Table

        f, p = snap.frame, snap.params
        colour = {Phase.idle: "green", Phase.endurance: "yellow", Phase.avoidance: "red"}[f.phase]
        table = Table.grid(padding=(0, 2))
        table.add_column(style="bold")
        table.add_column()
        raw = "—" if f.distance_raw_cm is None else f"{f.distance_raw_cm:.1f}"
        table.add_row("distance", f"{f.distance_cm:.1f} cm (raw {raw})")
        table.add_row("calibration", describe(snap.calibration))
        table.add_row("n", f"{f.n:.3f}")
        table.add_row(
            "s",
            f"{_s_bar(f.s, p.tolerance, p.max_dislike)} {f.s:.3f}  "
            f"(e_th {p.tolerance:g} |, e_max {p.max_dislike:g} ])",
        )
        table.add_row(
            "phase", f"[{colour}]{f.phase.value}[/] {f.motion}  intensity {f.intensity:.2f}"
        )
        table.add_row(
            "arm",
            " ".join(f"{x:7.1f}" for x in snap.command.target) + f"  speed {snap.command.speed}",
        )
        table.add_row(
            "loop",
            f"{snap.hz:.2f} Hz, worst frame {snap.worst_ms:.1f} ms, overruns {snap.overruns}",
        )
        st = snap.sensor
        bad = f", last: {st.last_bad!r}" if st.bad else ""
        table.add_row(
            "sensor",
            f"{st.readings} readings, {st.no_echo} no echo, {st.bad} bad lines{bad}"
            + (f"  [bold red]{snap.stale}[/]" if snap.stale else ""),
        )
        table.add_row("audience", str(snap.audience))
        for text in filter(None, [*self._messages, snap.typing]):
            table.add_row("", text)
        title = f"avoidctl  t={snap.time_s:.1f} s  frame {f.frame}"
        self._live.update(
            Panel(table, title=title, subtitle=snap.status or "Ctrl-C to stop"), refresh=True
        )

    def close(self) -> None:
        self._live.stop()


class PlainView:
    """One line per event (avoidance, phase change, message) and a status line a second."""

    def __init__(self, out: Any = None) -> None:
        self.out = out or sys.stdout
        self._phase: Phase | None = None
        self._started = False

    def _print(self, text: str) -> None:
        print(text, file=self.out, flush=True)

    def message(self, text: str) -> None:
        self._print(text)

    def show(self, snap: Snapshot) -> None:
        if not self._started:  # the panel's calibration row, which never changes in a run
            self._started = True
            self._print(f"sensor calibration: {describe(snap.calibration)}")
        f = snap.frame
        changed = f.phase is not self._phase
        self._phase = f.phase
        if f.event or changed or f.frame % 10 == 0:
            tag = "AVOID" if f.event else f.phase.value
            self._print(
                f"t={snap.time_s:7.2f}s frame {f.frame:5d} {tag:9s} {f.motion:14s} "
                f"d={f.distance_cm:6.1f}cm n={f.n:.3f} s={f.s:.3f} i={f.intensity:.2f} "
                f"| {snap.hz:5.2f} Hz worst {snap.worst_ms:4.1f} ms overruns {snap.overruns} "
                f"bad lines {snap.sensor.bad}"
            )

    def close(self) -> None:
        pass


def make_view(live: bool) -> View:
    return LiveView() if live and sys.stdout.isatty() else PlainView()
