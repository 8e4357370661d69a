"""What a fit varies: the profile keys named by ``--params``, each on an axis between its
bounds, and the map between a point of the unit cube (where the optimiser works) and the
``--set`` overrides that make that point a profile.

A key of a relationship (``tolerance``, ``a``, ``decay``, ...) is the fitted
relationship's own (``decay``: its override of the profile's decay); a dotted key is
taken as given. Bounds not given default to a range around the profile's value (a
quarter to four times it, or 0-1 for a value of 0) cut back to what the profile's
validation accepts, found by building the profile at each end: the very check a
``--set`` goes through. The axis of a scale spanning more than a factor of 4 is
geometric, so a grid over it is as fine at its small end as at its large one; a
fraction such as the decay stays linear (its effect grows toward 1, not toward 0).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.config.pipeline import Setup, with_overrides
from avoidctl.config.relationship import Relationship
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import RelationshipName

RELATIONSHIP_KEYS = tuple(k for k in Relationship.model_fields if k != "anchors")
_BISECTIONS = 14
LINEAR = frozenset({"decay", "closeness", "idle_floor", "approach_gain", "hold_s"})


@dataclass(frozen=True)
class Axis:
    """One fitted key: its ``--set`` name, the profile's value and its bounds."""

    key: str
    override: str
    start: float
    lo: float
    hi: float

    @property
    def geometric(self) -> bool:
        """A scale (a, b, tolerance, a distance) spanning more than a factor of 4; a
        fraction or a gain from 0 (LINEAR) stays linear."""
        if self.override.rpartition(".")[2] in LINEAR:
            return False
        return self.lo * self.hi > 0 and max(self.hi / self.lo, self.lo / self.hi) > 4

    def value(self, u: float) -> float:
        """The value at ``u`` in [0, 1] along the axis."""
        u = float(u)
        if self.geometric:
            return self.lo * float((self.hi / self.lo) ** u)
        return self.lo + u * (self.hi - self.lo)

    def unit(self, value: float) -> float:
        if self.geometric:
            return math.log(value / self.lo) / math.log(self.hi / self.lo)
        return (value - self.lo) / (self.hi - self.lo)


def overrides(axes: Sequence[Axis], point: np.ndarray) -> list[str]:
    """The ``--set`` values that put a profile at ``point`` (unit coordinates)."""
    return [f"{a.override}={a.value(u)!r}" for a, u in zip(axes, point.tolist(), strict=True)]


def override_key(key: str, relationship: RelationshipName) -> str:
    return f"{relationship.value}.{key}" if key in RELATIONSHIP_KEYS else key


def axes_of(
    setup: Setup, keys: Sequence[str], bounds: dict[str, tuple[float, float]], rel: RelationshipName
) -> list[Axis]:
    """The axes of ``--params`` keys, with ``--bounds`` (by key as given) or defaults."""
    problems: list[Problem] = []
    axes = []
    for key in keys:
        name = override_key(key, rel)
        try:
            start = current_value(setup, name)
            lo, hi = bounds[key] if key in bounds else default_bounds(setup, name, start)
            for end in (lo, hi):
                _valid(setup, name, end, f"--bounds {key}")
            axes.append(Axis(key, name, start, lo, hi))
        except InputError as exc:
            problems.extend(exc.problems)
    unused = sorted(set(bounds) - set(keys))
    problems += [Problem("is not among --params", field=f"--bounds {k}") for k in unused]
    if problems:
        raise InputError(problems)
    return axes


def current_value(setup: Setup, name: str) -> float:
    """The profile's value of a ``--set`` key (a relationship's decay falls back on the
    profile's; a and b of anchors are the curve through them); only real numbers fit."""
    parts = name.split(".")
    if parts[0] in RelationshipName.__members__:
        parts = ["relationships", *parts]
    node: Any = setup.loaded.profile
    for part in parts:
        if not hasattr(node, part):
            known = [*RELATIONSHIP_KEYS, *type(node).model_fields]
            close = difflib.get_close_matches(part, known, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise InputError(
                Problem(f"no such profile value to fit{hint}", field=f"--params {name}")
            )
        parent, node = node, getattr(node, part)
    if isinstance(parent, Relationship) and node is None:
        if parts[-1] in ("a", "b"):
            node = parent.curve()[parts[-1] == "b"]
        elif parts[-1] == "decay":
            node = setup.loaded.profile.decay
    if isinstance(node, bool) or not isinstance(node, float):
        what = "a whole number" if isinstance(node, int) else "not a number"
        raise InputError(
            Problem(
                f"is {what}: a fit varies real numbers (give it with --set instead)",
                field=f"--params {name}",
            )
        )
    return node


def default_bounds(setup: Setup, name: str, start: float) -> tuple[float, float]:
    """A quarter to four times ``start`` (0-1 for 0), each end moved toward ``start``
    until the profile accepts it."""
    if start == 0:
        lo, hi = 0.0, 1.0
    else:
        lo, hi = sorted((start / 4, start * 4))
    return _accepted(setup, name, start, lo), _accepted(setup, name, start, hi)


def _accepted(setup: Setup, name: str, start: float, end: float) -> float:
    """The value nearest ``end`` on the way from ``start`` that validates (bisection)."""
    if _ok(setup, name, end):
        return end
    good, bad = start, end
    for _ in range(_BISECTIONS):
        middle = (good + bad) / 2
        good, bad = (middle, bad) if _ok(setup, name, middle) else (good, middle)
    return good


def _ok(setup: Setup, name: str, value: float) -> bool:
    try:
        with_overrides(setup, [f"{name}={value!r}"])
    except InputError:
        return False
    return True


def _valid(setup: Setup, name: str, value: float, field: str) -> None:
    try:
        with_overrides(setup, [f"{name}={value!r}"])
    except InputError as exc:
        raise InputError(
            [Problem(f"{value:g} is not a value the profile accepts:", field=field), *exc.problems]
        ) from None


def parse_bounds(specs: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``KEY=LO:HI``, each key once, LO below HI."""
    out: dict[str, tuple[float, float]] = {}
    for spec in specs:
        key, sep, text = spec.partition("=")
        lo_text, colon, hi_text = text.partition(":")
        try:
            lo, hi = float(lo_text), float(hi_text)
        except ValueError:
            lo = hi = math.nan
        where = f"--bounds {spec}"
        if not sep or not colon or not key.strip() or not (math.isfinite(lo) and math.isfinite(hi)):
            raise InputError(
                Problem("expected KEY=LO:HI with numbers, e.g. tolerance=0.3:3", field=where)
            )
        if lo >= hi:
            raise InputError(Problem(f"LO {lo:g} is not below HI {hi:g}", field=where))
        if key.strip() in out:
            raise InputError(Problem("is given twice", field=where))
        out[key.strip()] = (lo, hi)
    return out


def parse_checks(specs: Sequence[str], axes: Sequence[Axis]) -> list[np.ndarray]:
    """``--check KEY=V,KEY=V``: a value for each fitted key, within its bounds; the
    points in unit coordinates."""
    points = []
    keys = [a.key for a in axes]
    for spec in specs:
        where = f"--check {spec}"
        values: dict[str, float] = {}
        for part in spec.split(","):
            key, sep, text = (x.strip() for x in part.partition("="))
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not sep or not math.isfinite(value):
                raise InputError(
                    Problem("expected KEY=V,KEY=V with numbers, e.g. tolerance=1.1", field=where)
                )
            if key not in keys or key in values:
                said = "is given twice" if key in values else "is not among --params"
                raise InputError(Problem(f"{key} {said} ({', '.join(keys)})", field=where))
            values[key] = value
        missing = [k for k in keys if k not in values]
        if missing:
            raise InputError(Problem(f"give a value for {', '.join(missing)} too", field=where))
        for axis in axes:
            if not axis.lo <= values[axis.key] <= axis.hi:
                raise InputError(
                    Problem(
                        f"{axis.key} {values[axis.key]:g} is outside its bounds {axis.lo:g} "
                        f"to {axis.hi:g}: widen --bounds {axis.key}=LO:HI",
                        field=where,
                    )
                )
        points.append(np.clip([axis.unit(values[axis.key]) for axis in axes], 0.0, 1.0))
    return points
