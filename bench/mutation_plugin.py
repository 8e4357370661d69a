"""The pytest plugin that mutmut's runs load (``[tool.mutmut] pytest_add_cli_args`` in
pyproject.toml); bench/mutation.py explains the measurement. Normal test runs never load it.

1. Only tests that run in this process. A test that starts ``python -m avoidctl`` (through
   ``run_cli``, ``start_run``, ``subprocess`` itself or any helper of the test suite that
   does) runs a fresh interpreter that imports avoidctl from the install, not the mutated
   copy in mutants/, so it can never kill a mutant: it only costs time. Each collected
   test is deselected when its function, or a fixture it uses, reaches the ``subprocess``
   module (or ``os.system``/``os.posix_spawn``/``os.exec*``/``pty.spawn``), following every
   name it references into the functions and classes defined under tests/, however deep
   (conftest.py, harness.py, the test module's own helpers, nested functions). No list of
   names to keep up to date: a new helper or test is judged by what it calls.
2. A guard behind that check: a selected test that starts a process all the same fails
   with a message saying so. mutmut runs the selected tests on the unmutated code first
   ("Running clean tests") and stops if one fails, so a miss stops the measurement
   instead of hiding in it.
3. Every trampoline must be the mutated copy: in mutmut's runs, avoidctl has to come from
   mutants/ (the working directory then); anything else stops the run.
4. Hypothesis, reproducibly: the ``ci`` profile (derandomized, no example database, no
   deadline) without the shrink and explain phases, so a mutant's verdict does not depend
   on the run's random seed, on what an earlier mutant left in a database, or on a slow
   trampoline, and a failing example is not spent time shrinking.

The selection is written to mutants/mutation-tests.json during mutmut's stats run, for
bench/mutation.py to report.
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

SPAWNING_MODULES = {"subprocess"}
SPAWNING_FUNCTIONS = {
    "os": {
        "system",
        "popen",
        "posix_spawn",
        "posix_spawnp",
        "spawnl",
        "spawnle",
        "spawnlp",
        "spawnlpe",
        "spawnv",
        "spawnve",
        "spawnvp",
        "spawnvpe",
        "execl",
        "execle",
        "execlp",
        "execlpe",
        "execv",
        "execve",
        "execvp",
        "execvpe",
    },
    "pty": {"spawn"},
}


def _tests_dir(config: pytest.Config) -> Path:
    return (Path(str(config.rootpath)) / "tests").resolve()


def _code_objects(code: types.CodeType) -> Iterator[types.CodeType]:
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _code_objects(const)


def _defined_under(obj: Any, folder: Path) -> bool:
    try:
        source = inspect.getsourcefile(obj)
    except TypeError:
        return False
    return source is not None and Path(source).resolve().is_relative_to(folder)


def _unwrap(function: Any) -> Any:
    inner = getattr(getattr(function, "hypothesis", None), "inner_test", None)
    return inspect.unwrap(inner if inner is not None else function)


def starts_a_process(function: Any, folder: Path, seen: set[int] | None = None) -> str | None:
    """Why ``function`` may start a process, following the names it references into
    functions and classes defined under ``folder``; None when it cannot."""
    seen = set() if seen is None else seen
    function = _unwrap(function)
    if id(function) in seen:
        return None
    seen.add(id(function))
    if isinstance(function, type):
        for member in vars(function).values():
            member = getattr(member, "__func__", member)
            if inspect.isfunction(member):
                reason = starts_a_process(member, folder, seen)
                if reason:
                    return reason
        return None
    code = getattr(function, "__code__", None)
    if code is None:
        return None
    namespace = dict(getattr(function, "__globals__", {}))
    for cell, name in zip(function.__closure__ or (), code.co_freevars, strict=True):
        try:
            namespace[name] = cell.cell_contents
        except ValueError:  # an empty cell
            continue
    where = f"{function.__qualname__} ({Path(code.co_filename).name})"
    for each in _code_objects(code):
        names = set(each.co_names)
        if names & SPAWNING_MODULES:  # `import subprocess` inside the function, or the global
            return f"{where} uses subprocess"
        for name in names | set(each.co_freevars):
            value = namespace.get(name)
            module = getattr(value, "__name__", None) if inspect.ismodule(value) else None
            if module in SPAWNING_MODULES:
                return f"{where} uses {module}"
            if module in SPAWNING_FUNCTIONS and names & SPAWNING_FUNCTIONS[module]:
                return f"{where} calls {module}.{sorted(names & SPAWNING_FUNCTIONS[module])[0]}"
            if getattr(value, "__module__", None) in SPAWNING_MODULES and callable(value):
                return f"{where} calls {value.__module__}.{getattr(value, '__name__', name)}"
            owner = getattr(value, "__module__", None)
            if (
                owner in SPAWNING_FUNCTIONS
                and getattr(value, "__name__", None) in (SPAWNING_FUNCTIONS[owner])
            ):
                return f"{where} calls {owner}.{value.__name__}"
            if (inspect.isfunction(value) or isinstance(value, type)) and _defined_under(
                value, folder
            ):
                reason = starts_a_process(value, folder, seen)
                if reason:
                    return f"{where} -> {reason}"
    return None


def _fixture_functions(item: pytest.Item) -> Iterator[Any]:
    info = getattr(item, "_fixtureinfo", None)
    for definitions in getattr(info, "name2fixturedefs", {}).values():
        for definition in definitions:
            yield definition.func


def item_starts_a_process(item: pytest.Item, folder: Path) -> str | None:
    function = getattr(item, "function", None)
    if function is None:
        return "not a Python test function"
    reason = starts_a_process(function, folder)
    if reason:
        return reason
    for fixture in _fixture_functions(item):
        if _defined_under(fixture, folder):
            reason = starts_a_process(fixture, folder)
            if reason:
                return f"fixture {reason}"
    return None


def pytest_configure(config: pytest.Config) -> None:
    from hypothesis import Phase, settings

    settings.register_profile(
        "mutation",
        parent=settings.get_profile("ci"),
        phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target],
        print_blob=False,
    )
    settings.load_profile("mutation")
    if os.environ.get("MUTANT_UNDER_TEST"):  # one of mutmut's runs
        import avoidctl.step.model

        here = Path.cwd().resolve()
        source = Path(avoidctl.step.model.__file__).resolve()
        if not source.is_relative_to(here):
            raise pytest.UsageError(
                f"avoidctl is imported from {source}, not from the mutated copy under {here}"
            )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    folder = _tests_dir(config)
    kept: list[pytest.Item] = []
    excluded: dict[str, str] = {}
    for item in items:
        reason = item_starts_a_process(item, folder)
        if reason:
            excluded[item.nodeid] = reason
        else:
            kept.append(item)
    if excluded:
        config.hook.pytest_deselected(items=[i for i in items if i.nodeid in excluded])
        items[:] = kept
    if os.environ.get("MUTANT_UNDER_TEST") == "stats":
        selection = {"selected": [i.nodeid for i in kept], "excluded": excluded}
        Path("mutation-tests.json").write_text(json.dumps(selection, indent=1), encoding="utf-8")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Any:
    original = subprocess.Popen.__init__

    def refuse(self: subprocess.Popen[Any], args: Any, *rest: Any, **kwargs: Any) -> None:
        raise RuntimeError(
            f"{item.nodeid} starts a process ({args!r}), which cannot see the mutants, and "
            "bench/mutation_plugin.py did not see it coming: teach starts_a_process about it"
        )

    subprocess.Popen.__init__ = refuse  # type: ignore[method-assign]
    try:
        return (yield)
    finally:
        subprocess.Popen.__init__ = original  # type: ignore[method-assign]
