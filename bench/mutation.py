"""Mutation testing of the step: how many small changes to its code the fast tests notice.

mutmut (`pip install -e '.[mutation]'`) copies avoidctl to mutants/ and rewrites each
function of the step's modules (avoidctl/step/model.py, envelope.py, animate.py,
curve.py, stages.py) into mutants, each with one small change: a comparison or an
operator swapped, a number or a string changed, a boolean flipped, an argument dropped
or set to None, a return value or an assignment replaced. This bench draws a seeded
sample of those mutants (or takes them all) and has mutmut run, for each one, the tests
that call the function it changed. A mutant is *killed* when one of them fails, *timed
out* when they run past mutmut's limit (a loop that no longer ends: counted as
detected), and *survives* when they all pass; "no test" marks a survivor whose function
no selected test calls at all. Score = (killed + timed out) / mutants.

What is mutated and which tests run is `[tool.mutmut]` in pyproject.toml: the fast,
in-process tests of tests/test_model.py, test_motion.py, test_safety.py, test_replay.py
and test_step_properties.py. A test that starts `python -m avoidctl` imports the
unmutated install, so it can never kill a mutant: bench/mutation_plugin.py (loaded by
mutmut's pytest runs) deselects every test that reaches `subprocess`, and fails any
selected test that starts a process all the same. mutmut itself checks that the tests
import the mutated copy (its "forced fail" run makes every mutated function raise and
stops unless tests fail), and the plugin stops the run if avoidctl is imported from
anywhere but mutants/.

Printed: per module, mutants, killed, survived (and of those, no test), timed out, score;
the tests that were left out and why; every survivor with its line and its change as a
diff, for a person to judge; wall times. mutants/ is rebuilt on every run and left
behind for `mutmut show NAME` or `mutmut browse`. A measurement, not a CI gate.

    python bench/mutation.py [--sample 300] [--seed 1] [--all] [--jobs N] [--root DIR] [--json]

--root measures another checkout, such as a snapshot of HEAD (`git worktree add
/tmp/mut-base HEAD`), so tests being written in the work tree do not leak into the
figure; it needs pyproject.toml's `[tool.mutmut]` and bench/mutation_plugin.py.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import io
import json
import os
import platform
import random
import re
import shutil
import subprocess
import sys
import time
import tomllib
from collections import Counter
from importlib.metadata import version
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
HUNK = re.compile(r"^@@ -(\d+)")
RUN_MUTMUT = "from mutmut.__main__ import cli; cli(prog_name='mutmut')"
COLUMNS = ("mutants", "killed", "survived", "no test", "timed out", "other")


def machine() -> str:
    """As bench/loop.py names it (not imported: that would import avoidctl here)."""
    return (
        f"{platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, {platform.system()}"
    )


def check_root(root: Path) -> dict[str, Any]:
    pyproject = root / "pyproject.toml"
    if not pyproject.is_file():
        raise SystemExit(f"{root} has no pyproject.toml")
    settings = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("tool", {}).get("mutmut")
    if settings is None:
        raise SystemExit(f"{pyproject} has no [tool.mutmut] section (see this repo's)")
    if not (root / "bench" / "mutation_plugin.py").is_file():
        raise SystemExit(f"{root} has no bench/mutation_plugin.py, which [tool.mutmut] loads")
    return dict(settings)


def generate(jobs: int) -> float:
    """mutmut's own first step (as `mutmut run` takes it): the copy and the mutants. Run
    here so that the names can be sampled before any test runs; `mutmut run` then finds
    them up to date and keeps them. In the working directory, the root."""
    from mutmut.__main__ import copy_also_copy_files, copy_src_dir, create_mutants
    from mutmut.mutation.trampoline import set_mutant_under_test

    started = time.monotonic()
    set_mutant_under_test("mutant_generation")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            copy_src_dir()
            copy_also_copy_files()
            create_mutants(jobs)
    finally:
        os.environ.pop("MUTANT_UNDER_TEST", None)
    return time.monotonic() - started


def exit_codes() -> dict[Path, dict[str, int | None]]:
    """Each mutated source file's mutants and their results so far (None: not run)."""
    from mutmut.mutation.data import SourceFileMutationData
    from mutmut.utils.file_utils import walk_mutatable_files

    by_path = {}
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        by_path[Path(path)] = dict(data.exit_code_by_key)
    return by_path


def choose(names: list[str], sample: int | None, seed: int) -> list[str]:
    if sample is None or sample >= len(names):
        return sorted(names)
    return sorted(random.Random(seed).sample(sorted(names), sample))


def run_mutmut(names: list[str], jobs: int, log: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k != "MUTANT_UNDER_TEST"}
    command = [sys.executable, "-c", RUN_MUTMUT, "run", "--max-children", str(jobs), *names]
    started = time.monotonic()
    with log.open("w", encoding="utf-8") as out:
        proc = subprocess.run(command, stdout=out, stderr=subprocess.STDOUT, env=env, check=False)
    elapsed = time.monotonic() - started
    if proc.returncode != 0:
        tail = log.read_text(encoding="utf-8", errors="replace").replace("\r", "\n")
        tail = "\n".join(line for line in tail.splitlines() if line.strip())[-4000:]
        raise SystemExit(f"mutmut run failed ({proc.returncode}); the end of {log}:\n{tail}")
    return elapsed


def _function_node(tree: ast.Module, function: str, cls: str | None) -> ast.AST | None:
    body: list[ast.stmt] = tree.body
    if cls is not None:
        owner = next((n for n in body if isinstance(n, ast.ClassDef) and n.name == cls), None)
        body = owner.body if owner is not None else []
    return next(
        (
            n
            for n in body
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.name == function
        ),
        None,
    )


def source_line(lines: list[str], tree: ast.Module, name: str, diff: list[str]) -> int | None:
    """The line of the source file where the mutant's change is. The diff is of the
    function alone, counted from its first line (decorators, or a comment above it)."""
    from mutmut.utils.format_utils import orig_function_and_class_names_from_key

    function, cls = orig_function_and_class_names_from_key(name)
    node = _function_node(tree, function, cls)
    if node is None:
        return None
    assert isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
    top = min([node.lineno] + [d.lineno for d in node.decorator_list])
    offset, removed = None, None
    for line in diff:
        if match := HUNK.match(line):
            offset = int(match.group(1))
        elif offset is None or line.startswith(("---", "+++")):
            continue
        elif line.startswith(("-", "+")):
            removed = line[1:].strip() if line.startswith("-") else None
            break
        else:
            offset += 1
    if offset is None:
        return None
    estimate = top + offset - 1
    if removed:
        matches = [
            i + 1
            for i in range(max(top - 10, 0), node.end_lineno or len(lines))
            if lines[i].strip() == removed
        ]
        if matches:
            return min(matches, key=lambda i: abs(i - estimate))
    return estimate


def survivors(by_path: dict[Path, list[tuple[str, str]]]) -> list[dict[str, Any]]:
    """Each mutant not killed: its module, line, name, result and change (the diff's
    lines)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    found = []
    for path, names in sorted(by_path.items()):
        text = path.read_text(encoding="utf-8")
        lines, tree = text.splitlines(), ast.parse(text)
        for name, status in names:
            diff = get_diff_for_mutant(name, path=path).splitlines()
            changes = [
                line for line in diff if line[:1] in "-+" and not line.startswith(("---", "+++"))
            ]
            found.append(
                {
                    "module": str(path),
                    "line": source_line(lines, tree, name, diff),
                    "mutant": name.rpartition(".")[2],
                    "status": status,
                    "change": changes,
                }
            )
    found.sort(key=lambda s: (s["module"], s["line"] or 0, s["mutant"]))
    return found


def measure(args: argparse.Namespace) -> dict[str, Any]:
    root = Path(args.root).resolve()
    settings = check_root(root)
    os.chdir(root)  # mutmut reads its configuration from, and writes mutants/ to, here
    shutil.rmtree(root / "mutants", ignore_errors=True)
    generation_s = generate(args.jobs)
    before = exit_codes()
    module_of = {name: path for path, codes in before.items() for name in codes}
    chosen = choose(list(module_of), None if args.all else args.sample, args.seed)
    run_s = run_mutmut(chosen, args.jobs, root / "mutants" / "mutation-run.log")

    from mutmut.stats import status_by_exit_code

    after = exit_codes()
    counts: dict[str, Counter[str]] = {str(path): Counter() for path in sorted(before)}
    left: dict[Path, list[tuple[str, str]]] = {}
    for name in chosen:
        path = module_of[name]
        status = status_by_exit_code[after[path].get(name)]
        column = {
            "killed": "killed",
            "survived": "survived",
            "no tests": "no test",
            "timeout": "timed out",
        }.get(status, "other")
        row = counts[str(path)]
        row["mutants"] += 1
        row[column] += 1
        if column != "killed":
            left.setdefault(path, []).append((name, status))
    modules = {}
    total: Counter[str] = Counter()
    for module, row in counts.items():
        total.update(row)
        modules[module] = _row(row)
    selection_file = root / "mutants" / "mutation-tests.json"
    selection = json.loads(selection_file.read_text()) if selection_file.exists() else {}
    return {
        "machine": machine(),
        "mutmut": version("mutmut"),
        "root": str(root),
        "commit": _commit(root),
        "mutated": sorted(settings.get("only_mutate", [])),
        "tests": settings.get("pytest_add_cli_args_test_selection", []),
        "mutants_generated": {str(p): len(c) for p, c in sorted(before.items())},
        "sample": "all" if args.all else {"size": len(chosen), "seed": args.seed},
        "jobs": args.jobs,
        "wall_s": {"generation": round(generation_s, 1), "mutmut_run": round(run_s, 1)},
        "modules": modules,
        "all": _row(total),
        "tests_selected": len(selection.get("selected", [])),
        "tests_excluded": selection.get("excluded", {}),
        "not_killed": survivors(left),
    }


def _row(row: Counter[str]) -> dict[str, Any]:
    # a survivor whose code no test runs is a survivor: "no test" says how many of them
    out: dict[str, Any] = {c: row[c] for c in COLUMNS}
    out["survived"] += row["no test"]
    detected = row["killed"] + row["timed out"]
    out["score"] = round(detected / row["mutants"], 4) if row["mutants"] else None
    return out


def _commit(root: Path) -> str | None:
    proc = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=False,
    )
    return proc.stdout.strip() or None


def _left_out(excluded: dict[str, str]) -> list[str]:
    """One line per test function, its parametrized cases counted."""
    cases: dict[str, list[str]] = {}
    for test, why in excluded.items():
        cases.setdefault(test.partition("[")[0], []).append(why.partition(" -> ")[2] or why)
    return [
        f"{test}{f' ({len(whys)} cases)' if len(whys) > 1 else ''}: {whys[0]}"
        for test, whys in cases.items()
    ]


def report(result: dict[str, Any]) -> str:
    sample = result["sample"]
    drawn = "all tested" if sample == "all" else f"{sample['size']} drawn (seed {sample['seed']})"
    generated = sum(result["mutants_generated"].values())
    out = [
        f"machine: {result['machine']}; mutmut {result['mutmut']}; {result['root']} at "
        f"{result['commit']}",
        f"mutants: {generated} generated, {drawn}; {result['jobs']} workers",
        f"wall time: {result['wall_s']['generation']} s generating, "
        f"{result['wall_s']['mutmut_run']} s in mutmut run",
        f"tests: {result['tests_selected']} in-process tests selected; "
        f"{len(result['tests_excluded'])} left out because they start a process",
        "",
        f"{'module':<28}" + "".join(f"{c:>10}" for c in COLUMNS) + f"{'score':>10}",
    ]
    rows = [*result["modules"].items(), ("all", result["all"])]
    for module, row in rows:
        score = "-" if row["score"] is None else f"{100 * row['score']:.1f} %"
        cells = "".join(f"{row[c]:>10}" for c in COLUMNS)
        out.append(f"{module:<28}{cells}{score:>10}")
    out += ["", "left out (they start a process):"]
    out += [f"  {line}" for line in _left_out(result["tests_excluded"])] or ["  none"]
    lived = [s for s in result["not_killed"] if s["status"] in ("survived", "no tests")]
    rest = [s for s in result["not_killed"] if s not in lived]
    out += ["", "survivors:", *_listing(lived)]
    out += ["", "timed out (counted as detected) and other results:", *_listing(rest)]
    return "\n".join(out)


def _listing(mutants: list[dict[str, Any]]) -> list[str]:
    out, module = [], None
    for s in mutants:
        if s["module"] != module:
            module = s["module"]
            out.append(f"  {module}")
        note = {"survived": "", "no tests": " (no test runs this function)"}.get(
            s["status"], f" ({s['status']})"
        )
        out.append(f"    line {s['line']}  {s['mutant']}{note}")
        out += [f"        {line}" for line in s["change"]]
    return out or ["  none"]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sample", type=int, default=300, help="mutants to draw (default 300)")
    parser.add_argument("--seed", type=int, default=1, help="the draw's seed (default 1)")
    parser.add_argument("--all", action="store_true", help="every mutant, no sample")
    parser.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="mutants tested at once"
    )
    parser.add_argument("--root", default=str(REPO), help="the checkout to measure")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.sample < 1 or args.jobs < 1:
        parser.error("--sample and --jobs take a positive number")
    result = measure(args)
    print(json.dumps(result, indent=2) if args.json else report(result))


if __name__ == "__main__":
    main()
