"""A sweep's combinations without a profile each, where that gives the very same numbers.

Building a combination the ordinary way (overrides applied, the profile validated, its
Pipeline built) costs far more than stepping it. For keys that each set only their own
numbers of the step, and whose only check together with another key is a relationship's
e_max > e_th, every combination is its values' single-value pipelines merged: the fields
each value changes from the sweep's base are laid over the base, and the e_max > e_th
rule is checked for all combinations at once. Which numbers a key can change is declared
(LOCAL_KEYS, PROFILE_KEYS), not inferred from its values, for a value may change nothing
from the base and still matter together with another key (a relationship's decay equal to
the profile's, which a profile decay swept beside it would then not override; e_th times
an idle floor of 0). Two keys that can change one number, another key, or a value that
changes a number its key is not declared to change: built the ordinary way.
``build_grid`` checks each value alone the ordinary way before either, so every value is
validated as a profile.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.step.animate import Avoidance
from avoidctl.step.model import Params
from avoidctl.step.names import RelationshipName

# a relationship's keys that touch nothing but these numbers of the step (``av.``: of the
# avoidance); amplitude_gain is not one: the motions' envelope check takes the largest
LOCAL_KEYS = {
    "tolerance": ("tolerance", "idle_floor"),  # the step's idle floor is idle_floor * e_th
    "max_dislike": ("max_dislike",),
    "personal_space_cm": ("personal_space_cm",),
    "approach_gain": ("approach_gain",),
    "approach_ref_cm_s": ("approach_ref_cm_s",),
    "speed_gain": ("av.speed_gain",),
    "decay": ("decay",),
}
PROFILE_KEYS = {"decay": ("decay",), "idle_floor": ("idle_floor",)}  # the profile's own
# the Avoidance's numbers (its curve is the motion's: no local key changes it)
AVOIDANCE_FIELDS = ("speed_min", "speed_max", "speed_gain", "speed_cap", "return_s")

Built = tuple[Params, Avoidance]
Target = tuple[RelationshipName | None, str]
Delta = tuple[dict[str, Any], dict[str, Any]]  # the Params and Avoidance fields changed
STEP = 1 << 16  # combinations checked at a time


def local_key(key: str) -> Target | None:
    """(relationship, field) of ``friend.tolerance`` or ``relationships.friend.tolerance``
    when the field is one of LOCAL_KEYS, (None, key) for PROFILE_KEYS; else None."""
    if key in PROFILE_KEYS:
        return None, key
    parts = key.split(".")
    if parts[0] == "relationships":
        parts = parts[1:]
    if len(parts) != 2 or parts[0] not in RelationshipName.__members__:
        return None
    return (RelationshipName(parts[0]), parts[1]) if parts[1] in LOCAL_KEYS else None


def delta(base: Built, built: Built) -> Delta:
    """The Params and Avoidance fields of ``built`` that differ from ``base``'s."""
    (p0, av0), (p1, av1) = base, built
    params = {
        f.name: getattr(p1, f.name)
        for f in dataclasses.fields(p1)
        if f.name != "avoidance_frames" and getattr(p1, f.name) != getattr(p0, f.name)
    }
    avoidance = {f: getattr(av1, f) for f in AVOIDANCE_FIELDS if getattr(av1, f) != getattr(av0, f)}
    return params, avoidance


def merged_combinations(
    keys: Sequence[str],
    deltas: list[list[Delta]],
    start: Built,
    values: Sequence[Sequence[float]],
    base_values: Callable[[RelationshipName, str], float],
) -> tuple[Iterator[Rows], int | None] | None:
    """Every combination's numbers (``Rows``), in ``combinations`` order, from each
    value's ``delta`` from ``start`` (the sweep's base), and the index of the first
    combination that breaks e_max > e_th (None: none does); None when the keys cannot be
    merged (then each combination is built the ordinary way)."""
    targets = [local_key(key) for key in keys]
    if any(t is None for t in targets) or len(set(targets)) != len(targets):
        return None
    declared = [set(_declared(target)) for target in targets]  # type: ignore[arg-type]
    if sum(len(d) for d in declared) != len(set().union(*declared)):
        return None  # two keys can change one number: merging them would not be exact
    for each, allowed in zip(deltas, declared, strict=True):
        changed = {
            f for params, avoidance in each for f in [*params, *(f"av.{a}" for a in avoidance)]
        }
        if not changed <= allowed:
            return None  # a value changed more than its key is declared to
    first_bad = _first_invalid(targets, values, base_values)  # type: ignore[arg-type]
    return _merged(start, deltas), first_bad


def _declared(target: Target) -> tuple[str, ...]:
    rel, field = target
    return PROFILE_KEYS[field] if rel is None else LOCAL_KEYS[field]


@dataclass(frozen=True)
class Rows:
    """Some consecutive combinations' numbers, a field at a time: ``value(name)`` of a
    Params field, or of an Avoidance one as ``av.NAME``; ``first`` is the first one's
    (Params, Avoidance)."""

    count: int
    value: Callable[[str], np.ndarray]
    first: Built


def field_of(built: Built, name: str) -> Any:
    """A Params field of ``built``, or ``av.NAME`` of its Avoidance (``av.total_s``: how
    long its motion and return take)."""
    p, av = built
    if name == "av.total_s":
        return av.curve.end_s + av.return_s
    return getattr(av, name[3:]) if name.startswith("av.") else getattr(p, name)


def built_rows(each: Iterator[Built], size: int) -> Iterator[Rows]:
    """Rows of ``size`` combinations built one by one (each dropped once its numbers are
    taken: a Params holds some 2 KB)."""
    while chunk := list(itertools.islice(each, size)):
        yield Rows(
            len(chunk),
            lambda name, chunk=chunk: np.array([field_of(b, name) for b in chunk]),  # type: ignore[misc]
            chunk[0],
        )


def _merged(start: Built, deltas: list[list[Delta]]) -> Iterator[Rows]:
    """The combinations STEP at a time, each field an array: the base's, or for a key
    that changes it, its values' laid out along the grid (as ``np.ndindex`` orders it)."""
    shape = tuple(len(each) for each in deltas)
    by_key: list[dict[str, np.ndarray]] = []
    for each in deltas:  # each key's values of each field one of them changes
        names = {
            n for params, avoidance in each for n in [*params, *(f"av.{a}" for a in avoidance)]
        }
        names |= {"av.total_s"} if any(avoidance for _, avoidance in each) else set()
        values = [_one(start, [[d]], [0]) for d in each]
        by_key.append({n: np.array([field_of(v, n) for v in values]) for n in names})
    total = math.prod(shape)
    for first in range(0, total, STEP):
        at = np.unravel_index(np.arange(first, min(first + STEP, total)), shape)
        count = len(at[0])

        def value(name: str, at: tuple[np.ndarray, ...] = at, count: int = count) -> np.ndarray:
            for k, fields in enumerate(by_key):
                if name in fields:
                    laid: np.ndarray = fields[name][at[k]]
                    return laid
            return np.full(count, field_of(start, name))

        yield Rows(count, value, _one(start, deltas, [int(k[0]) for k in at]))


def _one(start: Built, deltas: list[list[Delta]], combo: Sequence[int]) -> Built:
    """One combination's (Params, Avoidance), its values' changes laid over ``start``."""
    base_params, base_avoidance = start
    params: dict[str, Any] = {}
    avoidance: dict[str, Any] = {}
    for k, i in enumerate(combo):
        params.update(deltas[k][i][0])
        avoidance.update(deltas[k][i][1])
    av = dataclasses.replace(base_avoidance, **avoidance) if avoidance else base_avoidance
    return dataclasses.replace(base_params, **params, avoidance_frames=av.frames), av


def _first_invalid(
    targets: Sequence[Target],
    values: Sequence[Sequence[float]],
    base_values: Callable[[RelationshipName, str], float],
) -> int | None:
    """The first combination (in ``combinations`` order) with a relationship's swept
    max_dislike not above its tolerance, checked vectorized, STEP combinations at a time
    (a grid of the whole product took 8 bytes a combination for each key)."""
    shape = tuple(len(v) for v in values)
    swept = [np.asarray(v, dtype=float) for v in values]
    rels = {r for r, _ in targets if r is not None}
    total = math.prod(shape)
    for first in range(0, total if rels else 0, STEP):
        at = np.unravel_index(np.arange(first, min(first + STEP, total)), shape)
        bad = np.zeros(len(at[0]), dtype=bool)
        for rel in rels:
            limits: dict[str, Any] = {}
            for name in ("tolerance", "max_dislike"):
                k = [k for k, t in enumerate(targets) if t == (rel, name)]
                limits[name] = swept[k[0]][at[k[0]]] if k else base_values(rel, name)
            bad |= limits["max_dislike"] <= limits["tolerance"]
        hit = np.flatnonzero(bad)
        if len(hit):
            return first + int(hit[0])
    return None
