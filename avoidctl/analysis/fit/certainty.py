"""How sure a fit is: each key's 95 % interval from a bootstrap whose method is named, the
number of trials and participants behind it, the fitted keys' correlations, and whether
the data determine each key.

What is resampled is what is independent. A participant's trials share that participant
(their tolerance, their way of marking), so resampling trials would count thirty trials
of one person as thirty people's worth of evidence about the group. So when every trial
names its participant and there are at least MIN_PARTICIPANTS of them, the group's
bootstrap resamples participants with replacement, each drawn with all their trials (a
cluster bootstrap); a participant's own interval resamples their trials. A table whose
trials do not all name a participant, or of fewer participants, is resampled over trials,
and the method says so and why. Each sample re-picks the best point from the fit's loss
table (see ``search``): the picks, one row per sample, give the intervals and the
correlations alike.

The correlation of two keys is Spearman's, of their picks: from the bootstrap rather than
from the loss's curvature at the optimum, because the loss is a sum of squared errors of
frame times, flat in steps or kinked where a trial's crossing moves by a frame, so its
second derivatives at one point say little, and a curvature pictures a quadratic bowl
where a trade-off is a long curved valley (the tolerance against the decay follows
n / (1 - decay)); the picks are the very samples the intervals come from and follow the
valley whatever its shape. Ranks, so that a geometric axis gives the same value as its
unit coordinate and a curved valley counts as fully as a straight one. Two keys whose
picks correlate beyond TRADE_OFF trade off: the data fix a combination of them rather
than each; both are then not determined (``--write`` refuses them unless ``--force``),
unless each of their intervals is narrow all the same (at most PINNED of its range).
A key fitted beside one whose interval reaches a bound of the search is not determined
either: the bootstrap's picks of the other pile up at that bound, which hides how the two
go together (their correlation is cut off there), and the key's own interval holds only
with the other held at the bound.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidctl.analysis.fit.space import Axis
from avoidctl.analysis.fit.table import resampled

AT_BOUND = 0.02  # of a key's search range: an interval this near its end reaches it
WIDE = 0.5  # an interval over more of the range than this: the data hardly pin the key
MIN_TRIALS = 5  # fewer trials than this: a bootstrap of them gives no interval worth a number
# resampling k participants gives C(2k-1, k) distinct groups: 10 for 3, 35 for 4, about
# the 40 that a 2.5th and a 97.5th percentile need to be distinct values
MIN_PARTICIPANTS = 4
TRADE_OFF = 0.9  # |r| beyond this: two keys trade off
PINNED = 0.15  # keys that trade off are determined all the same if each interval is this narrow
PERCENTILE = "percentile 95 %, widened to hold the estimate"
OVER_PARTICIPANTS = f"bootstrap over participants (each with all their trials), {PERCENTILE}"
OVER_TRIALS = f"bootstrap over trials, {PERCENTILE}"
OWN_TRIALS = f"bootstrap over the participant's trials under the group's prior, {PERCENTILE}"
CORRELATION = "Spearman's rank correlation of the bootstrap's picks"


@dataclass(frozen=True)
class Sampling:
    """What the bootstrap resamples: ``weights`` (samples x trials) is how often each
    trial is in each sample; ``method`` names it; the trials and the participants (None:
    the trials do not name them) are those the intervals stand on."""

    method: str
    weights: np.ndarray
    trials: int
    participants: int | None


def group_sampling(participants: Sequence[str], draws: int, rng: np.random.Generator) -> Sampling:
    """The group's bootstrap, of trials whose participants are ``participants`` (one name
    per trial, empty when the trial names none): over participants when every trial names
    one and there are enough of them, else over trials, saying why."""
    count = len(participants)
    names = list(dict.fromkeys(participants))
    if not all(participants):
        named = len([name for name in names if name]) or None
        why = "not every trial names its participant" if named else "no participant ids"
        return Sampling(f"{OVER_TRIALS} ({why})", resampled(count, draws, rng), count, named)
    if len(names) < MIN_PARTICIPANTS:
        why = f"{len(names)} participant(s), too few to resample: at least {MIN_PARTICIPANTS}"
        return Sampling(f"{OVER_TRIALS} ({why})", resampled(count, draws, rng), count, len(names))
    of_trial = np.array([names.index(name) for name in participants])
    drawn = resampled(len(names), draws, rng)
    return Sampling(OVER_PARTICIPANTS, drawn[:, of_trial], count, len(names))


def own_sampling(trials: int, draws: int, rng: np.random.Generator) -> Sampling:
    """A participant's bootstrap: over their own trials."""
    return Sampling(OWN_TRIALS, resampled(trials, draws, rng), trials, 1)


@dataclass(frozen=True)
class Estimate:
    """A fitted value, its 95 % interval (None: too few trials for one), the trials and
    participants behind it, and why the value is not determined by the data, if it is not
    (its interval reaches a bound of the search or covers most of it, or it trades off
    with another key; then --write refuses it unless --force)."""

    value: float
    ci: tuple[float, float] | None
    trials: int
    participants: int | None
    undetermined: str | None = None

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "value": self.value,
            "ci": None if self.ci is None else list(self.ci),
            "trials": self.trials,
            "participants": self.participants,
            "determined": self.undetermined is None,
        }
        if self.undetermined is not None:
            out["why"] = self.undetermined
        return out


def estimate(
    axis: Axis, u: float, picks: np.ndarray, trials: int, participants: int | None = None
) -> Estimate:
    """The value at ``u`` (unit coordinates) with the interval of the bootstrap's
    ``picks`` of it, widened to hold the value when they all fall to one side of it (a
    refined point between the grid's cells), and what, if anything, leaves it undetermined."""
    if trials < MIN_TRIALS:
        few = f"too few trials ({trials}) for an interval"
        return Estimate(axis.value(u), None, trials, participants, few)
    lo, hi = _span(u, picks)
    why = None
    if _reaches_a_bound((lo, hi)):
        why = "its interval reaches a bound of the search (widen --bounds)"
    elif hi - lo > WIDE:
        why = f"its interval covers {100 * (hi - lo):.0f} % of the range searched"
    return Estimate(axis.value(u), (axis.value(lo), axis.value(hi)), trials, participants, why)


def _span(u: float, picks: np.ndarray) -> tuple[float, float]:
    """The picks' 95 % interval in unit coordinates, widened to hold ``u``."""
    lo, hi = np.percentile(picks, [2.5, 97.5]).tolist()
    return min(lo, u), max(hi, u)


def _reaches_a_bound(span: tuple[float, float]) -> bool:
    lo, hi = span
    return lo <= AT_BOUND or hi >= 1 - AT_BOUND


def _also_undetermined(found: Estimate, why: str) -> Estimate:
    """``found`` with one more reason it is not determined."""
    said = why if found.undetermined is None else f"{found.undetermined}; {why}"
    return dataclasses.replace(found, undetermined=said)


@dataclass(frozen=True)
class Correlation:
    """Two fitted keys' correlation over the bootstrap (None: one of them never varied),
    and whether they trade off."""

    keys: tuple[str, str]
    r: float | None

    @property
    def trade_off(self) -> bool:
        return self.r is not None and abs(self.r) > TRADE_OFF

    def warning(self) -> str | None:
        if not self.trade_off:
            return None
        first, second = self.keys
        return (
            f"{first} and {second} trade off (r = {self.r:+.2f} over the bootstrap): the "
            "data fix a combination of them more than each; fit one with the other given "
            "(--set), or add trials that tell them apart"
        )

    def as_json(self) -> dict[str, Any]:
        return {"keys": list(self.keys), "r": self.r, "trade_off": self.trade_off}


def correlations(axes: Sequence[Axis], picks: np.ndarray) -> list[Correlation]:
    """Every pair of keys' rank correlation over the picks (samples x keys)."""
    ranks = np.column_stack([tied_ranks(column) for column in picks.T])
    out = []
    for i, j in itertools.combinations(range(len(axes)), 2):
        a, b = ranks[:, i], ranks[:, j]
        r = None if a.std() == 0 or b.std() == 0 else float(np.corrcoef(a, b)[0, 1])
        out.append(Correlation((axes[i].key, axes[j].key), r))
    return out


def tied_ranks(values: np.ndarray) -> np.ndarray:
    """Each value's rank from 1, tied values sharing their ranks' mean: scipy.stats's
    rankdata (its "average" method), without importing scipy.stats (1.2 s, as long as a
    small fit takes)."""
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    starts = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]])
    ends = np.r_[starts[1:], len(values)]  # each run of ties: ranks starts+1 .. ends
    ranks = np.empty(len(values))
    ranks[order] = np.repeat((starts + 1 + ends) / 2, ends - starts)
    return ranks


@dataclass(frozen=True)
class Certainty:
    """A fit's (or a participant's) estimates, the keys' correlations, and the bootstrap's
    method and the participants it stands on (None: the trials do not name them)."""

    params: dict[str, Estimate]
    correlations: list[Correlation]
    method: str
    participants: int | None


def certainty(
    axes: Sequence[Axis], point: np.ndarray, picks: np.ndarray, sampling: Sampling
) -> Certainty:
    """The estimates at ``point`` from the bootstrap's ``picks`` (samples x keys, unit
    coordinates) under ``sampling``; a key that trades off with another is not determined
    unless both their intervals are narrow."""
    units = point.tolist()
    params = {
        axis.key: estimate(axis, u, picks[:, k], sampling.trials, sampling.participants)
        for k, (axis, u) in enumerate(zip(axes, units, strict=True))
    }
    spans = {axis.key: _span(units[k], picks[:, k]) for k, axis in enumerate(axes)}
    found = correlations(axes, picks)
    for pair in found:
        if not pair.trade_off or any(params[key].ci is None for key in pair.keys):
            continue
        if all(spans[key][1] - spans[key][0] <= PINNED for key in pair.keys):
            continue
        for key, other in (pair.keys, pair.keys[::-1]):
            why = f"it trades off with {other} (r = {pair.r:+.2f}): not determined jointly"
            params[key] = _also_undetermined(params[key], why)
    _beside_a_bound(params, spans)
    return Certainty(params, found, sampling.method, sampling.participants)


def _beside_a_bound(params: dict[str, Estimate], spans: dict[str, tuple[float, float]]) -> None:
    """Each key fitted beside one whose interval (``spans``, unit coordinates) reaches a
    bound: not determined."""
    bounded = [key for key, span in spans.items() if _reaches_a_bound(span)]
    for key, found in params.items():
        others = [k for k in bounded if k != key]
        if found.ci is None or not others or key in bounded:
            continue
        why = (
            f"it was fitted beside {', '.join(others)}, whose interval reaches a bound of "
            "the search: its own holds only with that key there (widen --bounds)"
        )
        params[key] = _also_undetermined(found, why)
