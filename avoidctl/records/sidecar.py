"""A run's sidecar read back for replay: the settings the run ran under and the files it
read (at its start and at each hot reload), checked against the log it sits beside.

A sidecar that cannot be read, lacks a field, has one of the wrong type, or does not fit
its log (another number of frames, a reload after the last frame) is the user's error
naming the file and the field: replaying a run under settings it did not run with,
without a word, is what the sidecar is there to prevent. (A log and its sidecar renamed
together, into a study's folder say, still replay.)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from avoidctl.config.input_files import read_input
from avoidctl.config.pipeline import Setup, Sources, setup_from_sources
from avoidctl.config.yamlfile import read_text
from avoidctl.errors import InputError, Problem
from avoidctl.records.run_files import existing_sidecar
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName


class _Fields(BaseModel):
    model_config = ConfigDict(strict=True, extra="ignore", frozen=True)


class _Calibration(_Fields):
    """As a calibration file is checked: a positive, finite scale and a finite offset."""

    scale: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    offset_cm: Annotated[float, Field(allow_inf_nan=False)]


class _Reload(_Fields):
    frame: Annotated[int, Field(ge=1)]
    source: Sources


class _Person(_Fields):
    """``run --person``: whose strain the run started from."""

    id: str
    start_strain: Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Sidecar(_Fields):
    """The fields replay needs, as ``avoidctl run`` writes them; the rest is for people."""

    log: str
    relationship: RelationshipName | Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
    dominance: Dominance
    overrides: list[str]
    calibration: _Calibration | None
    source: Sources
    frames: Annotated[int, Field(ge=0)] | None = None  # absent when the run was killed
    reloads: list[_Reload] = []
    person: _Person | None = None


@dataclass(frozen=True, slots=True)
class RunSettings:
    """What a run's sidecar says it ran under."""

    sidecar: Path
    relationship: RelationshipChoice  # a name, or a closeness (`run -r 0.5`)
    dominance: Dominance
    overrides: list[str]
    calibration: tuple[float, float]  # the sensor's (scale, offset_cm)
    source: Sources
    reloads: list[tuple[int, Sources]]  # the frame after which each reload took effect
    log_name: str  # the log beside it
    recorded_log: str  # the log's name when the run wrote it
    frames: int | None  # as many as the run logged, when it wrote its end
    start_strain: float  # the long-term strain the run started from (run --person)

    @property
    def finished(self) -> bool:
        """The run wrote its end (frames, reloads): it was not killed."""
        return self.frames is not None

    def check_length(self, frames: int) -> None:
        """An error naming the sidecar when its log, now read to the end, has another
        number of frames than the run logged, or fewer than a reload's frame (the log is
        streamed, so this is known only once replay has stepped it)."""
        source = str(self.sidecar)
        problems = []
        if self.frames is not None and self.frames != frames:
            problems.append(
                Problem(
                    f"says the run logged {self.frames} frames; {self.log_name} has {frames}",
                    source=source,
                    field="frames",
                )
            )
        for i, (frame, _) in enumerate(self.reloads):
            if frame > frames:
                problems.append(
                    Problem(
                        f"{frame} is after the log's last frame, {frames}",
                        source=source,
                        field=f"reloads.{i}.frame",
                    )
                )
        if problems:
            raise InputError(problems)

    def setups(self, overrides: list[str] | None = None) -> tuple[Setup, list[tuple[int, Setup]]]:
        """The setup the run started with and each it reloaded, from the stored files only,
        under the run's overrides and then ``overrides`` given on top (a motion these name
        that the run did not read is then looked up as ``load`` would)."""
        given = overrides is not None
        sets = [*self.overrides, *(overrides or [])]  # the run's, then those given (they win)
        where = str(self.sidecar)

        def setup(sources: Sources) -> Setup:
            return setup_from_sources(sources, sets, where, read_files=given)

        return setup(self.source), [(frame, setup(src)) for frame, src in self.reloads]

    def changed_files(self) -> list[str]:
        """The files the run read that are still there but no longer as it read them (each
        compared with the last version the run read)."""
        last: dict[str, str] = {}
        for sources in [self.source, *(src for _, src in self.reloads)]:
            for stored in [sources.profile, *sources.motions.values()]:
                last[stored.path] = stored.text
        changed = []
        for path, text in last.items():
            try:
                now = read_text(Path(path))
            except InputError:  # gone, or not readable: nothing to compare
                continue
            if now != text:
                changed.append(path)
        return changed


def read_sidecar(log: Path) -> RunSettings | None:
    """The settings in the sidecar beside a log (``LOG.run.json``, or an earlier run's
    ``LOG.json``: ``existing_sidecar``), or None when there is none; an error naming the
    sidecar when it is corrupt (its fit to the log's length is
    ``RunSettings.check_length``)."""
    path = existing_sidecar(log)
    if path is None:
        return None
    source = str(path)
    try:
        text = read_input(path, "sidecar")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(Problem(f"cannot read the run's sidecar: {exc}", source=source)) from None
    try:
        side = _Sidecar.model_validate_json(text)
    except ValidationError as exc:
        raise InputError([_problem(e, source) for e in exc.errors()]) from None
    problems = []
    after = 0
    for i, reload in enumerate(side.reloads):
        if reload.frame <= after:
            problems.append(
                Problem(
                    f"{reload.frame} is not after the reload before it, {after}",
                    source=source,
                    field=f"reloads.{i}.frame",
                )
            )
        after = reload.frame
    if problems:
        raise InputError(problems)
    calibration = side.calibration or _Calibration(scale=1.0, offset_cm=0.0)
    return RunSettings(
        sidecar=path,
        relationship=(
            RelationshipChoice(name=side.relationship)
            if isinstance(side.relationship, RelationshipName)
            else RelationshipChoice(closeness=side.relationship)
        ),
        dominance=side.dominance,
        overrides=side.overrides,
        calibration=(calibration.scale, calibration.offset_cm),
        source=side.source,
        reloads=[(r.frame, r.source) for r in side.reloads],
        log_name=log.name,
        recorded_log=Path(side.log).name,
        frames=side.frames,
        start_strain=0.0 if side.person is None else side.person.start_strain,
    )


def _problem(error: Any, source: str) -> Problem:
    """One of pydantic's errors, said of the sidecar's field."""
    field = ".".join(str(part) for part in error["loc"]) or None
    kind = error["type"]
    if kind == "json_invalid":
        return Problem(f"not valid JSON ({error['ctx'].get('error', error['msg'])})", source)
    if kind == "missing":
        return Problem("missing: the run always writes it", source=source, field=field)
    message = str(error["msg"])
    got = error.get("input")
    if isinstance(got, (int, float, str, bool)) or got is None:
        shown = repr(got)
        message = f"{message}, got {shown if len(shown) <= 60 else shown[:56] + ' ...'}"
    return Problem(message, source=source, field=field)
