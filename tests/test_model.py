"""The paper's model, frame by frame: clamp, dislike, accumulation and phases."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from avoidctl.step.model import Params, Phase, State, advance, clamp, momentary_dislike
from conftest import params


def run(p: Params, readings: list[float | None]) -> list:
    state = State()
    frames = []
    for raw in readings:
        state, block = advance(p, state, [raw])
        frames.append(block.frame(0))
    return frames


# The paper's worked examples ("Example Performance Flow", c = 0.7) as it prints them:
# (relationship, distance cm, n_t, first avoidance frame, the value s_t saturates at),
# n and s to its two places, None where it gives no number (and no avoidance). The
# model's numbers are rounded the same way and compared as text, so the acquaintance
# must saturate at what prints as 1.85 (the old fit's 1.867 prints 1.87 and fails).
PAPER_EXAMPLES = [
    ("friend", 30, "0.25", 7, None),
    ("friend", 10, None, 3, None),
    ("acquaintance", 30, "0.56", None, "1.85"),
    ("acquaintance", 20, None, 11, None),
    ("acquaintance", 10, None, 7, None),
]


def as_the_paper_prints(
    relationship: str, distance_cm: float, n_given: bool
) -> tuple[str | None, int | None, str | None]:
    """The model's (n, first avoidance frame, saturation) for a hand held still, rounded
    as the paper rounds. The saturation is s after 300 frames (0.7**300 ~ 1e-47: s has
    reached its fixed point), given only when no avoidance ever comes."""
    p = params(relationship)
    frames = run(p, [distance_cm] * 300)
    fired = [f.frame for f in frames if f.event == "avoid"]
    n = f"{frames[0].n:.2f}" if n_given else None
    if fired:
        return n, fired[0], None
    assert all(f.phase is Phase.endurance for f in frames)
    assert max(f.s for f in frames) < p.tolerance == 2.0
    assert frames[-1].s == frames[-2].s  # settled: this is the value it saturates at
    return n, None, f"{frames[-1].s:.2f}"


@pytest.mark.parametrize(("relationship", "distance_cm", "n", "frame", "s"), PAPER_EXAMPLES)
def test_the_papers_worked_examples_as_it_prints_them(
    relationship: str, distance_cm: float, n: str | None, frame: int | None, s: str | None
) -> None:
    model = as_the_paper_prints(relationship, distance_cm, n is not None)
    print(f"{relationship} at {distance_cm} cm, (n, frame, saturation):")
    print(f"  the paper {(n, frame, s)}\n  the model {model}")
    assert model == (n, frame, s)


def test_paper_rules_between_relationships() -> None:
    friend, acq = params("friend"), params("acquaintance")
    assert friend.tolerance < acq.tolerance and friend.max_dislike > acq.max_dislike
    assert acq.max_dislike - acq.tolerance < friend.max_dislike - friend.tolerance


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
def test_clamp(raw: float) -> None:
    p = params()
    d = clamp(np.array([raw]), p)[0]
    if raw < 2:
        assert d == 0
    elif raw > 450:
        assert d == 700
    else:
        assert d == raw


def test_no_dislike_outside_personal_space() -> None:
    p = params("friend")
    assert momentary_dislike(p.personal_space_cm, p) == 0
    assert momentary_dislike(p.personal_space_cm - 0.1, p) > 0
    assert momentary_dislike(700, p) == 0


def _numbers(p: Params) -> list[object]:
    """Every field but the avoidance's length, a bound method of its own motion copy."""
    return [getattr(p, f.name) for f in dataclasses.fields(p) if f.name != "avoidance_frames"]


@given(
    st.lists(st.one_of(st.none(), st.floats(min_value=-10, max_value=5000)), max_size=300),
    st.sampled_from(["stranger", "acquaintance", "friend", "partner"]),
    st.floats(min_value=0, max_value=0.99),
)
def test_s_never_exceeds_max_n_over_one_minus_c(
    readings: list[float | None], rel: str, c: float
) -> None:
    # as --set decay=c gives it: no relationship of the default profile has its own decay
    p = dataclasses.replace(params(rel), decay=c)
    assert _numbers(dataclasses.replace(params(rel), decay=0.5)) == _numbers(
        params(rel, overrides=["decay=0.5"])
    )
    frames = run(p, readings)
    if frames:
        bound = max(f.n for f in frames) / (1 - c)
        assert all(f.s <= bound * (1 + 1e-12) for f in frames)
        assert all(math.isfinite(f.s) and f.s >= 0 for f in frames)


def test_one_shot_retrigger_and_rearm_frame_by_frame() -> None:
    p = params("friend")
    frames = run(p, [10.0] * 100 + [700.0] * 60 + [10.0] * 10)
    events = [f for f in frames if f.event == "avoid"]
    # fires at frame 3 and plays its whole length at the intensity it fired with
    first = events[0]
    length = p.avoidance_frames(first.intensity)
    assert first.frame == 3 and length > 1
    for f in frames[2 : 2 + length]:
        assert f.phase is Phase.avoidance and f.intensity == first.intensity
        assert f.event == ("avoid" if f is frames[2] else "")
    # s is still above e_th when it ends: the next fires at once, with the current intensity
    second = events[1]
    assert second.frame == first.frame + length
    assert second.intensity == min(second.s / p.max_dislike, 1.0) != first.intensity
    # the hand leaves at frame 101; once the last action has played, no new one fires
    last = [f for f in events if f.frame <= 100][-1]
    end = last.frame + p.avoidance_frames(last.intensity)
    assert end < 160
    assert all(f.phase is not Phase.avoidance for f in frames[end - 1 : 160])
    # ...but the one playing when the hand left plays to its end, though s fell below e_th
    assert all(f.phase is Phase.avoidance for f in frames[100 : end - 1])
    assert any(f.s <= p.tolerance for f in frames[100 : end - 1])
    assert frames[159].phase is Phase.idle
    assert not [f for f in events if 100 < f.frame <= 160]
    # back at 10 cm from frame 161: re-armed, fires on the first crossing
    rearmed = next(f for f in frames[160:] if f.s > p.tolerance)
    assert rearmed.event == "avoid" and rearmed.frame == 163


def test_intensities() -> None:
    p = params("friend")
    frames = run(p, [10.0] * 3)
    assert frames[0].phase is Phase.endurance
    assert frames[0].intensity == pytest.approx(frames[0].s / p.tolerance)
    assert frames[2].intensity == pytest.approx(frames[2].s / p.max_dislike)
    capped = params("friend", overrides=["friend.max_dislike=0.8"])
    assert max(f.intensity for f in run(capped, [0.0] * 40)) == 1.0


def test_idle_floor() -> None:
    p = params("friend")
    frames = run(p, [30.0] * 3 + [700.0] * 30)
    tail = [f for f in frames[3:] if f.phase is Phase.endurance]
    assert tail and all(f.s > p.idle_floor for f in tail)
    assert (
        frames[-1].phase is Phase.idle and frames[-1].s <= p.idle_floor and frames[-1].motion == ""
    )


def test_missing_reading_holds_then_counts_as_nobody() -> None:
    p = params("friend")
    frames = run(p, [30.0] + [None] * 7)
    assert [f.distance_cm for f in frames] == [30.0] * 6 + [700.0] * 2
    assert frames[1].distance_raw_cm is None
    assert run(p, [None])[0].distance_cm == 700.0  # nothing to hold yet


def test_missing_reading_policy_from_profile() -> None:
    p = params("friend", overrides=["missing_reading.hold_s=0", "missing_reading.then_cm=100"])
    assert [f.distance_cm for f in run(p, [30.0, None])] == [30.0, 100.0]


def test_median_filter_rejects_two_bad_readings_in_five() -> None:
    p = params("friend", overrides=["median_window=5"])
    frames = run(p, [30.0, 30.0, 30.0, 0.0, 3300.0, 30.0])
    assert [f.distance_cm for f in frames[3:]] == [30.0, 30.0, 30.0]
    off = params("friend")
    assert [f.distance_cm for f in run(off, [30.0, 0.0, 3300.0])] == [30.0, 0.0, 700.0]


def test_decay_override_per_relationship() -> None:
    assert params("friend", overrides=["friend.decay=0.5"]).decay == 0.5
    assert params("acquaintance", overrides=["friend.decay=0.5"]).decay == 0.7
