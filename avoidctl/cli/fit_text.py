"""``avoidctl fit``'s text output (``--json`` is the fit's own ``as_json``): what a
researcher reads off the terminal, apart from the command's options and its work."""

from __future__ import annotations

from avoidctl.analysis.fit.certainty import CORRELATION, Estimate
from avoidctl.analysis.fit.pooling import ParticipantFit
from avoidctl.analysis.fit.search import Check, Fit, check_json


def print_fit(result: Fit, people: list[ParticipantFit]) -> None:
    """The fit as text: each key with its interval and what it stands on, the intervals'
    method and the keys' correlations, the fit's errors and loss, the --check points and
    each participant's values."""
    task = result.task
    unwanted = sum(t.observed_s is None for t in task.trials)
    print(
        f"{task.relationship.value}: {len(task.trials)} trial(s) ({unwanted} with no avoidance "
        f"wanted), miss penalty {task.miss_penalty_s:g} s, marks taken as the first avoidance "
        f"+ a reaction of {task.reaction_s:g} s"
    )
    width = max(len(a.key) for a in task.axes)
    for axis in task.axes:
        e = result.params[axis.key]
        print(
            f"  {axis.key:<{width}}  {e.value:.4g}  95% interval {_interval(e)}"
            f"  (profile {axis.start:.4g}, bounds {axis.lo:.4g} to {axis.hi:.4g}; {_behind(e)})"
        )
        if e.undetermined is not None:
            print(f"  {'':<{width}}  not determined: {e.undetermined}")
    print(f"  intervals: {result.sure.method}")
    for pair in result.sure.correlations:
        r = "none (one key's picks never varied)" if pair.r is None else f"{pair.r:+.2f}"
        said = ": they trade off" if pair.trade_off else ""
        print(f"  correlation of {pair.keys[0]} and {pair.keys[1]}: {r}{said} ({CORRELATION})")
    rmse = "none avoided on both sides" if result.rmse_s is None else f"{result.rmse_s:.3f} s"
    print(f"  rmse {rmse}; misses {result.misses} (avoided when not wanted, or not when wanted)")
    print(f"  loss {result.mean_loss:.6g} s² a trial (squared error; a miss at the penalty)")
    for check in result.checks:
        print("  " + _check_line(result, check))
    if people:
        print(f"  each participant's intervals: {people[0].sure.method}")
    for person in people:
        shown = ", ".join(
            f"{k} {e.value:.4g} {_interval(e)} (alone {person.unpooled[k]:.4g})"
            + ("" if e.undetermined is None else " not determined")
            for k, e in person.params.items()
        )
        print(f"  {person.name} ({len(person.trials)} trials): {shown}")


def _check_line(result: Fit, check: Check) -> str:
    """A --check point's loss beside the fit's, and what the fit made of it."""
    said = check_json(result, check)
    values = ",".join(f"{k}={v:.6g}" for k, v in said["params"].items())
    line = f"--check {values}: loss {said['loss']:.6g} (the fit's {said['fit_loss']:.6g})"
    if said["searched_from"]:
        line += "; better than the grid's best cell: a local search started from it"
    if said["is_answer"]:
        line += "; better than where the searches ended: it is the answer"
    return line


def _behind(e: Estimate) -> str:
    """The trials and participants an estimate stands on."""
    who = "participants not named" if e.participants is None else f"{e.participants} participant(s)"
    return f"{e.trials} trial(s), {who}"


def _interval(e: Estimate) -> str:
    return "none: too few trials" if e.ci is None else f"{e.ci[0]:.4g} to {e.ci[1]:.4g}"
