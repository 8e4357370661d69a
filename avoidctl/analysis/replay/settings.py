"""The settings of one replay, from a log, its run's sidecar and what a command gives.

A run's log replays as it ran: the profile and motion files as the run read them (and
each hot reload, at its frame), its ``--set`` values, relationship, Dominance, sensor
calibration and the strain it started from, all from its sidecar, for any of them not
given. What a command gives wins: ``--profile`` (then the run's files and reloads are
not used), ``-r``, ``-d``, ``--calibration``; ``--set`` goes on top of the run's own.
Every command that replays a log gets its settings here, in one pass down the layers:
the sidecar (records), then the profile and pipeline (configuration).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from avoidctl.analysis.figures.trace import Trace
from avoidctl.analysis.replay.stepping import Switches, replay, trace
from avoidctl.analysis.replay.summary import Summary
from avoidctl.config.calibration import applied, formula
from avoidctl.config.pipeline import Pipeline, Setup, load
from avoidctl.errors import InputError, Problem
from avoidctl.records.distance_log import DistanceLog
from avoidctl.records.sidecar import RunSettings, read_sidecar
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName

Warn = Callable[[str], None]


@dataclass(frozen=True, slots=True)
class ReplayOptions:
    """What a command gives on top of the run's sidecar (None: not given). ``overrides``
    None and ``[]`` differ: with --set given, a motion it names that the run did not read
    is looked up as loading a profile would. ``sidecar_hint``: a line added to every
    problem the sidecar is at fault for (what ``avoidctl replay`` offers instead)."""

    profile: str | None = None
    overrides: list[str] | None = None
    relationship: RelationshipChoice | None = None
    dominance: Dominance | None = None
    calibration: Path | None = None
    ignore_sidecar: bool = False
    sidecar_hint: str | None = None
    force_calibration: bool = False


@dataclass(frozen=True, slots=True)
class ReplaySettings:
    """One replay's pipeline, the run's reloads to switch to, the check that the sidecar
    fits the log (once it is read to its end) and the strain the run started from."""

    pipeline: Pipeline
    switches: Switches = ()
    check_length: Callable[[int], None] | None = None
    start_strain: float = 0.0
    calibration: str | None = None  # the one applied, in words; None: none

    def replay(
        self, log: DistanceLog, out: Path | None = None, audience: int | None = None
    ) -> Summary:
        """The log replayed under these settings (its frames written to ``out``)."""
        return replay(
            self.pipeline,
            log,
            out,
            switches=self.switches,
            check_length=self.check_length,
            audience=audience,
            start_strain=self.start_strain,
        )

    def trace(
        self, log: DistanceLog, label: str, audience: int | None = None
    ) -> tuple[Summary, Trace]:
        """The log replayed under these settings, its columns kept for a figure."""
        return trace(
            self.pipeline,
            log,
            label,
            self.switches,
            self.check_length,
            audience,
            self.start_strain,
        )


def settings_for(
    log: Path, given: ReplayOptions = ReplayOptions(), warn: Warn = lambda _: None
) -> ReplaySettings:
    """The settings to replay ``log`` with: its sidecar's (unless ``ignore_sidecar``, or it
    has none) under what ``given`` gives. ``warn`` is told what the user should know of
    the sidecar (files changed since the run, a log renamed alone, a run never finished)."""
    run = None
    if not given.ignore_sidecar:
        try:
            run = read_sidecar(log)
        except InputError as exc:
            raise _hinted(exc, given.sidecar_hint) from None
    return _settings(run, given, warn)


def as_run(run: RunSettings) -> ReplaySettings:
    """A run's log replayed as ``avoidctl replay LOG`` replays it, under its sidecar's
    settings alone."""
    return _settings(run, ReplayOptions(), lambda _: None)


def with_reloads(
    setup: Setup,
    reloads: list[tuple[int, Setup]],
    relationship: RelationshipName | RelationshipChoice | None,
    dominance: Dominance | None,
    calibration: tuple[float, float],
) -> tuple[Pipeline, Switches]:
    """The pipeline a replay starts with, and the switch to each reloaded setup at its
    frame, all under the same relationship, Dominance and calibration (a live reload
    keeps them)."""
    pipeline = Pipeline.build(setup, relationship, dominance, calibration)
    rel, dom = pipeline.relationship, pipeline.dominance
    return pipeline, [(frame, Pipeline.build(s, rel, dom, calibration)) for frame, s in reloads]


def _settings(run: RunSettings | None, given: ReplayOptions, warn: Warn) -> ReplaySettings:
    setup, reloads = _setups(run, given, warn)
    calibration = (1.0, 0.0) if run is None else run.calibration
    said = None if calibration == (1.0, 0.0) else f"the run's, {formula(*calibration)}"
    if given.calibration is not None:
        found, doubts = applied(given.calibration, given.force_calibration)
        for doubt in doubts:
            warn(f"{doubt}; applied all the same (--force-calibration)")
        calibration = (found.scale, found.offset_cm)
        said = f"{given.calibration} ({formula(*calibration)})"
    relationship = given.relationship or (None if run is None else run.relationship)
    dominance = given.dominance or (None if run is None else run.dominance)
    pipeline, switches = with_reloads(setup, reloads, relationship, dominance, calibration)
    if run is None:
        return ReplaySettings(pipeline, switches, calibration=said)
    checked = _fits_its_log(run, given)
    return ReplaySettings(pipeline, switches, checked, run.start_strain, said)


def _setups(
    run: RunSettings | None, given: ReplayOptions, warn: Warn
) -> tuple[Setup, list[tuple[int, Setup]]]:
    """The setup to replay with and the run's reloads to switch to: the run's own files as
    stored, unless --profile names another (then no reloads); either way under the run's
    --set values, then those given (which win)."""
    if run is None or given.profile is not None:
        overrides = [*(run.overrides if run is not None else []), *(given.overrides or [])]
        return load(given.profile or "default", overrides), []
    try:
        setups = run.setups(given.overrides)
    except InputError as exc:  # a stored file that does not validate: the sidecar's fault
        if any(str(run.sidecar) in (p.source or "") for p in exc.problems):
            raise _hinted(exc, given.sidecar_hint) from None
        raise
    changed = run.changed_files()
    if changed:
        warn(
            f"{', '.join(changed)} changed since the run; replaying with the files as the "
            f"run read them (stored in {run.sidecar})"
        )
    if run.recorded_log != run.log_name:
        warn(
            f"{run.sidecar} says it was written for {run.recorded_log}, not {run.log_name}: "
            "if the two were not renamed together, it is another run's"
        )
    if not run.finished:
        warn(
            f"{run.sidecar} was never finished (the run was killed?): it has the run's "
            "settings and reloads, but not how the run ended"
        )
    return setups


def _fits_its_log(run: RunSettings, given: ReplayOptions) -> Callable[[int], None]:
    """The check, once the log is read to its end, that the sidecar is this log's."""

    def check(frames: int) -> None:
        try:
            run.check_length(frames)
        except InputError as exc:
            raise _hinted(exc, given.sidecar_hint) from None

    return check


def _hinted(exc: InputError, hint: str | None) -> InputError:
    return exc if hint is None else InputError([*exc.problems, Problem(hint)])
