"""A study file (``NAME/study.yaml``): the conditions a participant meets, in which order,
how each trial ends, what the participant is told and asked. Validated like a profile
(every problem with file, line and field), and each condition's pipeline is built as the
run will build it, so a condition that would fail on the day fails ``study validate``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from avoidctl.config import library
from avoidctl.config.counterbalance import Scheme, order
from avoidctl.config.fields import StrictModel
from avoidctl.config.pipeline import Pipeline, load
from avoidctl.config.study_codebook import TRIAL_COLUMNS
from avoidctl.config.yamlfile import YamlDocument, read_yaml, validate
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName

STUDY_FILE = "study.yaml"
SCHEMA_FILE = "study.schema.json"
TEMPLATE = Path(__file__).with_name("study_template.yaml")
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
Name = Annotated[str, Field(pattern=NAME_PATTERN, max_length=64)]
# the export's own columns: an item or a setting of that name would hide one
EXPORT_COLUMNS = tuple(column.name for column in TRIAL_COLUMNS)
Scalar = str | int | float | bool


class Condition(StrictModel):
    """One setting of what the study varies; anything not given is the profile's."""

    name: Name = Field(description="its name in the plan, the export and the trial files")
    relationship: RelationshipName | Annotated[float, Field(ge=0, le=1)] | None = Field(
        None, description="who approaches: a name, or a closeness in [0, 1]"
    )
    dominance: Dominance | None = None
    audience: Annotated[int, Field(ge=0)] | None = Field(
        None, description="how many people watch (the live loop's audience; keys 0-9 change it)"
    )
    set: dict[str, Scalar] = Field(
        {}, description="profile values for this condition, as --set KEY=VALUE takes them"
    )

    @field_validator("relationship", mode="before")
    @classmethod
    def _name_or_closeness(cls, value: object) -> object:
        """One message for a word that is no relationship (not one per union branch)."""
        if isinstance(value, str) and value not in RelationshipName.__members__:
            names = ", ".join(RelationshipName)
            raise ValueError(f"expected one of {names}, or a closeness in [0, 1]")
        return value

    def overrides(self) -> list[str]:
        """``KEY=VALUE`` texts: a value in JSON, which ``--set`` reads back (as YAML) as is."""
        return [f"{key}={json.dumps(value)}" for key, value in self.set.items()]

    def settings(self) -> dict[str, Scalar]:
        """What this condition sets, by the export's column names."""
        out: dict[str, Scalar] = {}
        if self.relationship is not None:
            out["relationship"] = getattr(self.relationship, "value", self.relationship)
        if self.dominance is not None:
            out["dominance"] = self.dominance.value
        if self.audience is not None:
            out["audience"] = self.audience
        return {**out, **self.set}

    def relationship_choice(self) -> RelationshipChoice | None:
        if self.relationship is None:
            return None
        if isinstance(self.relationship, RelationshipName):
            return RelationshipChoice(name=self.relationship)
        return RelationshipChoice(closeness=self.relationship)


class TrialEnd(StrictModel):
    """A trial ends at ``duration_s`` at the latest; earlier ``settle_s`` after the first
    avoidance, or when the experimenter presses the end key."""

    duration_s: Annotated[float, Field(gt=0, le=3600)] = Field(
        description="the longest a trial lasts, in seconds"
    )
    settle_s: Annotated[float, Field(ge=0, le=600)] | None = Field(
        None, description="end this long after the first avoidance (none: at duration_s)"
    )
    end_key: bool = Field(True, description="the experimenter may end a trial with the 'e' key")


class Item(StrictModel):
    """One question: a Likert rating with its anchors, a number, or free text."""

    id: Name = Field(description="its column in the export")
    text: str = Field(min_length=1)
    kind: Literal["likert", "number", "text"] = "likert"
    points: Annotated[int, Field(ge=2, le=11)] = Field(5, description="likert: 1..points")
    anchors: tuple[str, str] | None = Field(
        None, description="likert: the words at 1 and at the top"
    )
    min: float | None = Field(None, description="number: the smallest answer")
    max: float | None = Field(None, description="number: the largest answer")
    source: str | None = Field(None, description="where the item comes from")

    @model_validator(mode="after")
    def _range(self) -> Item:
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min {self.min:g} is above max {self.max:g}")
        return self

    def check(self, answer: Any) -> str | None:
        """What is wrong with an answer, None when it fits (None itself: not answered)."""
        if answer is None:
            return None
        if self.kind == "text":
            return None if isinstance(answer, str) else "expected text"
        if isinstance(answer, bool) or not isinstance(answer, (int, float)):
            return "expected a number"
        if isinstance(answer, float) and not math.isfinite(answer):
            return f"expected a finite number, got {answer}"
        if self.kind == "likert" and (answer != int(answer) or not 1 <= answer <= self.points):
            return f"expected a whole number from 1 to {self.points}"
        if (self.min is not None and answer < self.min) or (
            self.max is not None and answer > self.max
        ):
            return f"expected a number in [{self.min}, {self.max}]"
        return None


class Questionnaire(StrictModel):
    after_trial: list[Item] = Field([], description="asked after each trial")
    at_end: list[Item] = Field([], description="asked once, after the last trial")

    @property
    def items(self) -> list[Item]:
        """Every item, in the order they are asked."""
        return [*self.after_trial, *self.at_end]


class Study(StrictModel):
    title: str = Field(min_length=1)
    profile: str = Field(
        "profile.yaml", description="a profile name, or a path (relative to the study folder)"
    )
    set: list[str] = Field([], description="--set KEY=VALUE overrides for every condition")
    conditions: list[Condition] = Field(min_length=1, max_length=100)
    trials_per_condition: Annotated[int, Field(ge=1, le=100)] = 1
    trial: TrialEnd
    counterbalance: Scheme = "latin_square"
    seed: int = Field(0, description="counterbalance: random: with the participant's id")
    briefing: str = Field("", description="shown before the first trial")
    consent: str | None = Field(None, description="a line the experimenter confirms first")
    questionnaire: Questionnaire = Questionnaire()

    @model_validator(mode="after")
    def _unique(self) -> Study:
        names = [c.name for c in self.conditions]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"condition names must differ; given twice: {', '.join(twice)}")
        items = [i.id for i in self.questionnaire.items]
        settings = {key for c in self.conditions for key in c.settings()}
        settings |= {item.partition("=")[0].strip() for item in self.set}
        taken = [i for i in items if items.count(i) > 1 or i in EXPORT_COLUMNS or i in settings]
        if taken:
            raise ValueError(
                f"questionnaire item ids must differ from each other, from the settings and "
                f"from the export's columns; not free: {', '.join(sorted(set(taken)))}"
            )
        return self


@dataclass(frozen=True, slots=True)
class LoadedStudy:
    study: Study
    folder: Path
    doc: YamlDocument

    @property
    def data_dir(self) -> Path:
        return self.folder / "data"

    def design(self) -> dict[str, Any]:
        """What decides the plan and what each trial is: the conditions (each with what it
        sets), the study's own --set values, how many trials of each, and the order. Every
        trial's sidecar keeps it, so a trial is known for what it was after study.yaml
        changes."""
        design = self._design()
        return {
            "version": hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()[:12],
            **design,
        }

    def _design(self) -> dict[str, Any]:
        s = self.study
        return {
            "conditions": {c.name: c.settings() for c in s.conditions},
            "set": s.set,
            "trials_per_condition": s.trials_per_condition,
            "counterbalance": s.counterbalance,
            "seed": s.seed,
        }

    def profile_ref(self) -> str:
        """The profile as ``load`` takes it: a path relative to the study folder, or a name."""
        given = self.study.profile
        if library.looks_like_path(given) or (self.folder / given).is_file():
            return str(self.folder / given)
        return given

    def pipeline(self, condition: Condition) -> Pipeline:
        """The condition's pipeline; a value it sets that the profile refuses is an error at
        the condition's line in the study file."""
        index = self.study.conditions.index(condition)
        try:
            setup = load(self.profile_ref(), [*self.study.set, *condition.overrides()])
            return Pipeline.build(setup, condition.relationship_choice(), condition.dominance)
        except InputError as exc:
            where = self.doc.problem(("conditions", index), f"condition {condition.name!r}")
            raise InputError([where, *exc.problems]) from None

    def idle_audiences(self) -> list[Problem]:
        """The conditions that set an audience their profile ignores (its expression is
        off for them): legal, as a study may hold the audience to compare with a profile
        that masks, and easy to miss."""
        return [
            self.doc.problem(
                ("conditions", index, "audience"),
                f"condition {condition.name!r} sets audience {condition.audience}, but "
                "expression is off for it: the audience changes nothing (the condition's "
                "set: {expression.enabled: true} turns it on)",
            )
            for index, condition in enumerate(self.study.conditions)
            if condition.audience
            and not self.pipeline(condition).setup.loaded.profile.expression.enabled
        ]

    def sequence(self, participant: str) -> list[Condition]:
        """The participant's trials in order: the counterbalanced order of the conditions,
        ``trials_per_condition`` times over."""
        study = self.study
        by_name = {c.name: c for c in study.conditions}
        names = order(study.counterbalance, list(by_name), participant, study.seed)
        if names is None:
            raise InputError(
                Problem(
                    f"{participant!r} has no number: a Latin square gives a participant the "
                    "row of their number (P01, P02, ...)",
                    field="--participant",
                )
            )
        return [by_name[name] for name in names] * study.trials_per_condition


def study_file(name: Path) -> Path:
    """``NAME/study.yaml`` for a study folder, or the file itself."""
    return name / STUDY_FILE if name.is_dir() or name.suffix not in (".yaml", ".yml") else name


def load_study(name: Path, *, check_conditions: bool = True) -> LoadedStudy:
    """Read and validate a study; with ``check_conditions``, every condition's pipeline is
    built (all problems at once)."""
    path = study_file(name)
    doc = read_yaml(path)
    loaded = LoadedStudy(validate(Study, doc), path.parent, doc)
    if check_conditions:
        problems: list[Problem] = []
        for condition in loaded.study.conditions:
            try:
                loaded.pipeline(condition)
            except InputError as exc:
                problems.extend(exc.problems)
        if problems:
            raise InputError(problems)
    return loaded


def study_schema() -> dict[str, Any]:
    """The JSON Schema editors use to check and complete study files."""
    schema = Study.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "avoidctl study"
    return schema


def new_study(folder: Path, profile: str = "default") -> Path:
    """A study folder that runs as it is: the commented template, its schema, and a copy of
    the profile (so the study keeps the exact profile it ran with, whatever happens to the
    original)."""
    if not re.fullmatch(NAME_PATTERN, folder.name):
        raise InputError(Problem("use letters, digits, '-', '_' or '.' only", field="NAME"))
    if folder.exists():
        raise InputError(
            Problem("already exists; a study is never overwritten", source=str(folder))
        )
    source = library.resolve("personalities", profile, "--profile")
    load(str(source))  # a profile that does not validate is refused before anything is made
    folder.mkdir(parents=True)
    shutil.copyfile(source, folder / "profile.yaml")
    (folder / SCHEMA_FILE).write_text(json.dumps(study_schema(), indent=2) + "\n")
    text = TEMPLATE.read_text(encoding="utf-8")
    (folder / STUDY_FILE).write_text(text.replace("TITLE", folder.name), encoding="utf-8")
    return folder / STUDY_FILE


class Answers(StrictModel):
    """``--answers FILE``: questionnaire answers for an unattended run (YAML or JSON)."""

    after_trial: dict[str, Any] = Field({}, description="item id -> answer, every trial")
    by_condition: dict[str, dict[str, Any]] = Field(
        {}, description="condition name -> {item id -> answer}: wins over after_trial"
    )
    at_end: dict[str, Any] = Field({}, description="item id -> answer, at the end")

    def for_condition(self, name: str) -> dict[str, Any]:
        return {**self.after_trial, **self.by_condition.get(name, {})}


def load_answers(path: Path, study: Study) -> Answers:
    """An answers file, each answer checked against its item (file:line for each problem)."""
    doc = read_yaml(path)
    answers = validate(Answers, doc)
    q = study.questionnaire
    trial_items = {i.id: i for i in q.after_trial}
    conditions = {c.name for c in study.conditions}
    problems = []
    groups: list[tuple[tuple[str, ...], dict[str, Any], dict[str, Item]]] = [
        (("after_trial",), answers.after_trial, trial_items),
        (("at_end",), answers.at_end, {i.id: i for i in q.at_end}),
    ]
    for name, given in answers.by_condition.items():
        if name not in conditions:
            known = ", ".join(sorted(conditions))
            problems.append(doc.problem(("by_condition", name), f"no such condition ({known})"))
        groups.append((("by_condition", name), given, trial_items))
    for loc, given, items in groups:
        for key, value in given.items():
            item = items.get(key)
            why = (
                f"no such item here (expected one of: {', '.join(items) or 'none'})"
                if item is None
                else item.check(value)
            )
            if why is not None:
                problems.append(doc.problem((*loc, key), why))
    if problems:
        raise InputError(problems)
    return answers
