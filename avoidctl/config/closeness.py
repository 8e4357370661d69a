"""Relationships on a continuous scale: the paper's Future Work, "mappings from
relationship to the parameters of n_t (a, b), the thresholds e_th, e_max, and the
Dominance setting, so that relationships can be handled on a continuous scale".

Each relationship has a closeness in [0, 1] (by default stranger 0, acquaintance 1/3,
friend 2/3, partner 1; a profile may set its own, strictly rising in that order). A
closeness between two neighbours, at the fraction t of the way from the less close (0)
to the closer (1), is the relationship with

- ln a, b and ln e_th linear in t: a = a0^(1-t) a1^t, so n(d) = a exp(b d) is the
  geometric blend n0(d)^(1-t) n1(d)^t (at t = 1/2, sqrt(n0 n1));
- personal space, e_max, decay, both motion gains and the approach keys (k, v_ref)
  linear in t.

Why ln e_th, not e_th. For a hand held still at d, s_t = n (1 - c^t) / (1 - c) and the
first avoidance is the first frame with s_t > e_th: it depends on
r = n(d) / ((1 - c) e_th) alone (none if r <= 1, else the sooner the larger r). With
ln a, b and ln e_th linear, ln r = ln a + b d - ln e_th - ln(1 - c) is linear in t
(for one decay c shared by the two), so r, and with it the first-avoidance time at a
fixed distance, moves monotonically from one neighbour's to the other's: between two
relationships in the shipped order, never sooner than the closer one, never later than
the less close. With e_th itself linear, ln r is not linear and need not be monotone:
at 22 cm the first avoidance went 17 -> 18 -> 22 -> never over closeness 0.33-0.36
(around the acquaintance's 1/3, toward the friend, who avoids there at frame 4). The
personal spaces shrink toward the partner, so a distance inside the closer one's is
inside every blend's.
e_max stays above e_th: a geometric mean is at most the arithmetic one, and each
e_max is above its e_th.

At a named relationship's own closeness the relationship is that one itself, not a
blend computed to the same numbers: its frames are the name's, bit for bit.
"""

from __future__ import annotations

import itertools
import math

from avoidctl.config.profile import Profile
from avoidctl.config.relationship import Relationship, scale
from avoidctl.errors import InputError, Problem
from avoidctl.step.names import RelationshipChoice, RelationshipName


def relationship_at(p: Profile, given: RelationshipName | RelationshipChoice) -> Relationship:
    """The relationship a name or a closeness stands for in profile ``p``: the named one;
    at a named one's closeness, that one itself; between two, their blend (see the
    module's docstring). A closeness outside the profile's scale is the user's error."""
    choice = RelationshipChoice.of(given)
    rels = p.relationships
    if choice.name is not None:
        return rels.get(choice.name)
    assert choice.closeness is not None
    c = choice.closeness
    points = scale(rels)
    for at, name in points:
        if c == at:
            return rels.get(name)
    (low, _), (high, _) = points[0], points[-1]
    if not low < c < high:
        raise InputError(
            Problem(
                f"closeness {c:g} is outside profile {p.name}'s scale, {low:g} (stranger) "
                f"to {high:g} (partner)",
                field="--relationship",
            )
        )
    (at0, name0), (at1, name1) = next(
        (lo, hi) for lo, hi in itertools.pairwise(points) if lo[0] < c < hi[0]
    )
    return blend(p, rels.get(name0), rels.get(name1), (c - at0) / (at1 - at0), c)


def _line(x0: float, x1: float, t: float) -> float:
    """x0 to x1 at t, linearly: exactly x0 where the two agree (a decay both share stays
    that decay, not one a rounding away)."""
    return x0 if x0 == x1 else (1 - t) * x0 + t * x1


def _log_line(x0: float, x1: float, t: float) -> float:
    """x0 to x1 at t, geometrically (ln x linear); exactly x0 where the two agree."""
    return x0 if x0 == x1 else math.exp(_line(math.log(x0), math.log(x1), t))


def blend(p: Profile, r0: Relationship, r1: Relationship, t: float, c: float) -> Relationship:
    """The relationship at ``t`` in (0, 1) from ``r0`` to ``r1``, with closeness ``c``."""
    (a0, b0), (a1, b1) = r0.curve(), r1.curve()
    decay0 = p.decay if r0.decay is None else r0.decay
    decay1 = p.decay if r1.decay is None else r1.decay
    return Relationship(
        a=_log_line(a0, a1, t),
        b=_line(b0, b1, t),
        personal_space_cm=_line(r0.personal_space_cm, r1.personal_space_cm, t),
        tolerance=_log_line(r0.tolerance, r1.tolerance, t),
        max_dislike=_line(r0.max_dislike, r1.max_dislike, t),
        decay=_line(decay0, decay1, t),
        amplitude_gain=_line(r0.amplitude_gain, r1.amplitude_gain, t),
        speed_gain=_line(r0.speed_gain, r1.speed_gain, t),
        approach_gain=_line(r0.approach_gain, r1.approach_gain, t),
        approach_ref_cm_s=_line(r0.approach_ref_cm_s, r1.approach_ref_cm_s, t),
        closeness=c,
    )
