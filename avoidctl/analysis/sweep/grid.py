"""A sweep's grid: the values of each ``--param``, every combination of them checked as a
profile before any frame is computed, and kept as columns of numbers, not as profiles.

Each value is first built on its own the ordinary way (overrides applied to the profile,
validated, its Pipeline built), so a value out of range is reported at once. Each
combination's numbers are then those replay would use: merged from its values' pipelines
where that is exact, with the combinations invalid together found in one check
(``sweep.merge``), else built the ordinary way too. Only those numbers are kept (a few
dozen bytes a combination), so a million combinations fit in memory. The key
``closeness`` is not a profile value but the relationship's place on the closeness scale
(``avoidctl.config.closeness``): each combination's pipeline is built at it, as
``replay -r VALUE`` builds its own.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from avoidctl.analysis.sweep.distinct import distinct_rows
from avoidctl.analysis.sweep.merge import (
    Built,
    Delta,
    Rows,
    built_rows,
    delta,
    merged_combinations,
)
from avoidctl.errors import InputError, Problem
from avoidctl.step.model import Params
from avoidctl.step.names import Dominance, RelationshipChoice, RelationshipName

if TYPE_CHECKING:  # a worker sweeping a grid needs none of the profile's validation
    from avoidctl.config.pipeline import Pipeline, Setup

CLOSENESS_KEY = "closeness"

MAX_COMBINATIONS = 1_000_000


@dataclass(frozen=True)
class SweepParam:
    key: str
    texts: list[str]


def _text(value: float) -> str:
    return str(int(value)) if value.is_integer() else repr(value)


def parse_param(spec: str) -> SweepParam:
    """``KEY=START:STOP:STEP`` (STOP included when a step lands on it), ``KEY=A,B,C`` or
    ``KEY=VALUE``."""
    key, sep, values = spec.partition("=")
    key = key.strip()
    where = f"--param {spec}"
    if not sep or not key or not values.strip():
        raise InputError(Problem("expected KEY=START:STOP:STEP or KEY=A,B,C", field=where))
    try:
        if ":" in values:
            parts = [float(x) for x in values.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step_ = parts
        else:
            numbers = [float(x) for x in values.split(",")]
            if not all(math.isfinite(x) for x in numbers):
                raise ValueError
            return SweepParam(key, [_text(x) for x in numbers])
    except ValueError:
        raise InputError(
            Problem("values must be finite numbers: START:STOP:STEP or A,B,C", field=where)
        ) from None
    if not all(math.isfinite(x) for x in (start, stop, step_)) or step_ <= 0:
        raise InputError(Problem("STEP must be a positive finite number", field=where))
    if stop < start:
        raise InputError(Problem(f"STOP {stop:g} is below START {start:g}", field=where))
    count = math.floor((stop - start) / step_ + 1e-9) + 1
    if count > MAX_COMBINATIONS:
        raise InputError(Problem(f"{count:,} values is too many", field=where))
    return SweepParam(key, [_text(round(start + i * step_, 12)) for i in range(count)])


def count_combinations(params: Sequence[SweepParam]) -> int:
    """How many combinations the grid has; an error saying what each ``--param`` gives
    when that is more than MAX_COMBINATIONS."""
    total = math.prod(len(p.texts) for p in params)
    if total > MAX_COMBINATIONS:
        each = " x ".join(f"{len(p.texts):,} ({p.key})" for p in params)
        raise InputError(
            f"{total:,} combinations is more than {MAX_COMBINATIONS:,}: {each}; "
            "sweep fewer values (a larger STEP) or fewer keys"
        )
    return total


def combinations(params: Sequence[SweepParam]) -> Iterator[tuple[str, ...]]:
    """The combinations in the order of the grid's columns: the last key varies fastest."""
    return itertools.product(*(p.texts for p in params))


# What the distances and approach speeds depend on: the calibration, clamp,
# missing-reading and median settings and the speed cap (combinations sharing them see
# the same distances and speeds); each with its type in Params.
SENSING_FIELDS: tuple[tuple[str, type[float] | type[int]], ...] = (
    ("scale", float),
    ("offset_cm", float),
    ("min_cm", float),
    ("below_min_cm", float),
    ("max_cm", float),
    ("above_max_cm", float),
    ("hold_frames", int),
    ("missing_cm", float),
    ("median_window", int),
    ("approach_max_cm_s", float),
)


def sensing_key(p: Params) -> tuple[float | int, ...]:
    """What of ``p`` the distances and approach speeds depend on (SENSING_FIELDS)."""
    return tuple(getattr(p, name) for name, _ in SENSING_FIELDS)


_COLUMNS = (
    "decay",
    "tolerance",
    "max_dislike",
    "idle_floor",
    "speed_min",
    "speed_max",
    "speed_gain",
    "speed_cap",
    "total_s",
)
BUILT_AT_ONCE = 256  # combinations built as profiles, their numbers taken together
# where each column's numbers come from: a Params field, or ``av.`` the Avoidance's
_COLUMN_FIELDS = {
    **{name: name for name in _COLUMNS[:4]},
    **{name: f"av.{name}" for name in _COLUMNS[4:]},
}
# Kept only when a combination needs them, else what the step does without them: n with
# no approach factor (gain 0; its v_ref then is any), s kept when an avoidance fires.
OPTIONAL_COLUMNS = {"approach_gain": 0.0, "approach_ref_cm_s": 1.0, "discharge": 1.0}
# What building takes a combination besides its numbers: its rows of a, b and personal
# space and of its sensing settings, and the finding of the distinct rows (``distinct_rows``)
BUILD_BYTES = 8 * (3 + len(SENSING_FIELDS)) + 56


@dataclass(frozen=True)
class Grid:
    """Every combination's numbers, one array per column (of OPTIONAL_COLUMNS only those
    some combination needs). ``group`` indexes the distinct sensing settings (``groups``:
    a row of SENSING_FIELDS each; ``group_of`` gives the Params the distances and
    approach speeds are computed with), ``curve`` the distinct curves of n (``curves``: a
    row of a, b and personal space each; ``curve_of`` gives its Params). Both are rows of
    numbers on ``base``, not a Params each: a sweep of a x b has a curve a combination,
    one of clamp.min_cm x clamp.max_cm a group, and 241k Params took 240 MB whatever
    --memory-budget said."""

    params: list[SweepParam]
    count: int
    columns: dict[str, np.ndarray]
    group: np.ndarray
    curve: np.ndarray
    base: Params  # the first combination's, without its approach factor and discharge
    groups: np.ndarray  # distinct sensing settings x SENSING_FIELDS
    curves: np.ndarray  # distinct curves x (a, b, personal_space_cm)

    def group_of(self, g: int) -> Params:
        """The Params of group ``g``: ``base`` with its sensing settings."""
        values = self.groups[g].tolist()
        changes: dict[str, Any] = {
            name: kind(v) for (name, kind), v in zip(SENSING_FIELDS, values, strict=True)
        }
        return dataclasses.replace(self.base, **changes)

    def curve_of(self, c: int) -> Params:
        """The Params of curve ``c``: ``base`` with its a, b and personal space."""
        a, b, personal_space_cm = self.curves[c].tolist()
        return dataclasses.replace(self.base, a=a, b=b, personal_space_cm=personal_space_cm)

    # the most a combination's numbers take (every column, group, curve, and its group's
    # and curve's rows when each has its own), for the budget before a grid is built
    BYTES_PER_COMBINATION = 8 * (
        len(_COLUMNS) + len(OPTIONAL_COLUMNS) + 2 + 3 + len(SENSING_FIELDS)
    )

    @property
    def bytes_per_combination(self) -> int:
        """What this grid's numbers take a combination: its columns, group, curve, and its
        share of the distinct groups' and curves' rows."""
        rows = self.groups.nbytes + self.curves.nbytes
        return 8 * (len(self.columns) + 2) + -(-rows // max(self.count, 1))

    def part(self, combos: slice | np.ndarray) -> Grid:
        """The combinations of ``combos``: a worker's slice (views of the columns, not
        copies), or some combinations by index (a fit sweeping its best points again);
        ``params`` stays the whole grid's, which labels the rows of a slice, not of an
        index."""
        if isinstance(combos, slice) and combos == slice(0, self.count):
            return self
        count = len(range(self.count)[combos]) if isinstance(combos, slice) else len(combos)
        return dataclasses.replace(
            self,
            count=count,
            columns={name: column[combos] for name, column in self.columns.items()},
            group=self.group[combos],
            curve=self.curve[combos],
        )


Progress = Callable[[int], None]


def _one_spelling_each(params: Sequence[SweepParam]) -> None:
    """A key swept under two spellings (``friend.tolerance`` and
    ``relationships.friend.tolerance``) would be set twice, the second silently winning:
    the rows labelled with the first would all be alike."""
    from avoidctl.config.overrides import full_key

    seen: dict[str, str] = {}
    for param in params:
        key = full_key(param.key)
        if key in seen:
            raise InputError(
                Problem(
                    f"{seen[key]!r} and {param.key!r} are one key ({key}): give its values once",
                    field="--param",
                )
            )
        seen[key] = param.key


def build_grid(
    setup: Setup,
    params: Sequence[SweepParam],
    relationship: RelationshipName | RelationshipChoice | None,
    dominance: Dominance | None,
    progress: Progress | None = None,
) -> Grid:
    """Check every combination and keep its numbers; ``progress(n)`` is told of every
    n combinations checked. A ``closeness`` key, when swept, is the relationship."""
    from avoidctl.config.pipeline import Pipeline, with_overrides

    _one_spelling_each(params)
    count = count_combinations(params)

    def build(settings: list[str]) -> Pipeline:
        overrides = [s for s in settings if s.partition("=")[0] != CLOSENESS_KEY]
        rel = relationship
        try:
            for setting in settings:
                key, _, text = setting.partition("=")
                if key == CLOSENESS_KEY:
                    rel = _closeness(text)
            pipe = Pipeline.build(with_overrides(setup, overrides), rel, dominance)
        except InputError as exc:
            what = "value" if len(settings) == 1 else "combination"
            raise InputError(
                [
                    Problem(f"the {what} {' '.join(settings)} is not a valid profile:"),
                    *exc.problems,
                ]
            ) from None
        if pipe.params.long_term is not None or pipe.params.expression is not None:
            raise InputError(  # the vectorized sweep computes the model without them
                "the profile has long_term or expression on; sweep and fit compute the "
                "paper's model (and the approach and after_avoidance keys) on a grid, not "
                "these: turn them off, or replay each setting (replay --compare audience)"
            )
        return pipe

    base = build([])
    start = (base.params, base.animator.avoidance)
    # each value alone first: one out of range is said at once; of its pipeline only what
    # it changes is kept (each held some 20 KB: a sweep of 1,000 values, 20 MB)
    deltas = [
        [delta(start, _built(build([f"{param.key}={text}"]))) for text in param.texts]
        for param in params
    ]
    columns = {name: np.empty(count) for name in _COLUMNS}
    senses = np.empty((count, len(SENSING_FIELDS)))  # each combination's sensing settings
    shapes = np.empty((count, 3))  # each combination's a, b and personal space
    basis: Params | None = None
    at = 0
    for rows in _combination_rows(setup, params, start, deltas, build):
        end = at + rows.count
        for name, field in _COLUMN_FIELDS.items():
            columns[name][at:end] = rows.value(field)
        _set_optional(columns, at, end, rows)
        if basis is None:  # for distances and speeds: n and s are the sweep's own
            basis = dataclasses.replace(rows.first[0], approach_gain=0.0, discharge=1.0)
        senses[at:end] = np.column_stack([rows.value(name) for name, _ in SENSING_FIELDS])
        shapes[at:end] = np.column_stack([rows.value(n) for n in ("a", "b", "personal_space_cm")])
        at = end
        if progress is not None:
            progress(rows.count)
    assert basis is not None  # a grid has a combination at least
    curve, first = distinct_rows(shapes)
    curve_rows = shapes[first]
    del shapes
    group, first = distinct_rows(senses)
    group_rows = senses[first]
    del senses
    return Grid(list(params), count, columns, group, curve, basis, group_rows, curve_rows)


def _built(pipe: Pipeline) -> Built:
    return pipe.params, pipe.animator.avoidance


def _combination_rows(
    setup: Setup,
    params: Sequence[SweepParam],
    start: Built,
    deltas: list[list[Delta]],
    build: Callable[[list[str]], Pipeline],
) -> Iterator[Rows]:
    """Every combination's numbers, some at a time: merged from what its values change
    from ``start`` where that is exact (``sweep.merge``), with the combinations invalid
    together found by one check; else each built the ordinary way (and dropped once its
    numbers are taken)."""
    keys = [p.key for p in params]

    def ordinary(combo: Sequence[str]) -> Built:
        return _built(build([f"{k}={v}" for k, v in zip(keys, combo, strict=True)]))

    rels = setup.loaded.profile.relationships
    merged = merged_combinations(
        keys,
        deltas,
        start,
        [[float(text) for text in p.texts] for p in params],
        lambda rel, name: float(getattr(rels.get(rel), name)),
    )
    if merged is None:
        return built_rows(map(ordinary, combinations(params)), BUILT_AT_ONCE)
    each, first_bad = merged
    if first_bad is not None:  # said as building it says it
        ordinary(next(itertools.islice(combinations(params), first_bad, None)))
    return each


def _closeness(text: str) -> RelationshipChoice:
    try:
        return RelationshipChoice(closeness=float(text))
    except ValueError:
        raise InputError(
            Problem("a closeness is a number in [0, 1]", field=f"--param {CLOSENESS_KEY}")
        ) from None


def _set_optional(columns: dict[str, np.ndarray], at: int, end: int, rows: Rows) -> None:
    """The approach and discharge settings of combinations at..end, in columns made when a
    combination first needs them (filled with OPTIONAL_COLUMNS's values for those before)."""
    count = len(columns["decay"])
    values = {name: rows.value(name) for name in OPTIONAL_COLUMNS}
    needed = {
        "approach_gain": bool((values["approach_gain"] != 0.0).any()),
        "discharge": bool((values["discharge"] != 1.0).any()),
    }
    needed["approach_ref_cm_s"] = needed["approach_gain"]
    for name, value in values.items():
        if name not in columns and needed[name]:
            columns[name] = np.full(count, OPTIONAL_COLUMNS[name])
        if name in columns:
            columns[name][at:end] = value
