"""The less close the relationship, the later the robot avoids (issue 14, item 1).

The paper: for a relationship in which true feelings are hard to express "the time to
reach the limit becomes longer", and its honne/tatemae section warns against rejecting
bluntly while the relationship is not close. So for a hand held still at any distance
inside both personal spaces, the first avoidance comes no earlier for a stranger than
for an acquaintance, no earlier for an acquaintance than for a friend, and no earlier for
a friend than for a partner, the close end of the scale (the profile's comments say
why); "never" is the latest of all. The shipped default profile once had it the other way
round for the stranger (frames 3/4/5/8 at 10/20/30/50 cm, the soonest of all four).

Everything goes through the real default profile and the real pipeline (``load``,
``Pipeline.build``, the ``Step.advance`` that run and replay use), for each Dominance.
"""

from __future__ import annotations

import itertools

import pytest

from avoidctl.config.pipeline import Pipeline, Setup, load
from avoidctl.step.names import Dominance, RelationshipName
from conftest import DEFAULT_PROFILE, NEVER, first_avoidance

# least close first: the paper's own list (stranger, acquaintance, friend, partner)
CLOSENESS = [
    RelationshipName.stranger,
    RelationshipName.acquaintance,
    RelationshipName.friend,
    RelationshipName.partner,
]
DISTANCES_CM = range(5, 121)  # every cm
# A still hand's s_t = n (1 - c^t) / (1 - c) has reached its floating-point fixed point
# long before 300 frames (0.7**300 ~ 1e-47), so no avoidance by then means none ever
# (checked below, not assumed).


@pytest.fixture(scope="module")
def setup() -> Setup:
    return load(str(DEFAULT_PROFILE))


def walk(setup: Setup, dominance: Dominance) -> dict[RelationshipName, dict[int, float]]:
    out = {}
    for rel in CLOSENESS:
        pipe = Pipeline.build(setup, rel, dominance)
        out[rel] = {d: first_avoidance(pipe, d) for d in DISTANCES_CM}
    return out


@pytest.mark.parametrize("dominance", list(Dominance))
def test_the_less_close_avoids_no_sooner_at_any_distance(
    setup: Setup, dominance: Dominance
) -> None:
    """Neighbours on the scale, each distance inside both personal spaces; the spaces
    nest (213 > 122 > 76 > 46 cm), so the order of any two follows from their
    neighbours'."""
    first = walk(setup, dominance)
    space = {rel: setup.loaded.profile.relationships.get(rel).personal_space_cm for rel in first}
    wrong = [
        f"{d} cm: {less.value} at {first[less][d]}, {closer.value} at {first[closer][d]}"
        for less, closer in itertools.pairwise(CLOSENESS)
        for d in DISTANCES_CM
        if d < min(space[less], space[closer]) and first[less][d] < first[closer][d]
    ]
    assert not wrong, "\n".join(wrong)
    # not by all four enduring for good: each avoids a hand at 10 cm, in strict order
    at_10 = [first[rel][10] for rel in CLOSENESS]
    assert NEVER not in at_10 and at_10 == sorted(at_10, reverse=True)
    assert len(set(at_10)) == len(at_10), at_10


def test_the_first_avoidance_does_not_depend_on_dominance(setup: Setup) -> None:
    """Dominance picks the motions, not when the limit is reached: one order for all
    three, so checking each above is checking the one model, three times over."""
    walks = [walk(setup, d) for d in Dominance]
    assert walks[0] == walks[1] == walks[2]
