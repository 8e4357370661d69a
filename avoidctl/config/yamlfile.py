"""YAML in, pydantic models out, with every error pointing at its file, line and field.

The file is parsed once with PyYAML's safe loader into a node tree (which keeps line
numbers) and constructed from that same tree, so a pydantic error location such as
``("relationships", "friend", "tolerance")`` can be walked back to the line it came from.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from avoidctl.config.input_files import read_input
from avoidctl.errors import InputError, Problem

M = TypeVar("M", bound=BaseModel)

_MAX_DEPTH = 50


class YamlDocument:
    """A parsed YAML file: its plain data, the node tree that knows the lines, and the
    text it was parsed from (a run stores it, so that its log replays as it ran)."""

    def __init__(self, source: str, data: Any, root: yaml.Node | None, text: str) -> None:
        self.source = source
        self.data = data
        self.root = root
        self.text = text

    def line_of(self, loc: tuple[int | str, ...]) -> int | None:
        """The 1-based line of the deepest node the location reaches."""
        node = self.root
        if node is None:
            return None
        line: int = node.start_mark.line + 1
        for part in loc:
            child = _child(node, part)
            if child is None:
                break
            key_node, node = child
            line = key_node.start_mark.line + 1
        return line

    def problem(self, loc: tuple[int | str, ...], message: str) -> Problem:
        field = ".".join(str(p) for p in loc) or None
        return Problem(message, source=self.source, line=self.line_of(loc), field=field)


def _child(node: yaml.Node, part: int | str) -> tuple[yaml.Node, yaml.Node] | None:
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode) and key.value == str(part):
                return key, value
    if isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
        item = node.value[part]
        return item, item
    return None


def _check_tree(node: yaml.Node, source: str, depth: int = 0, seen: set[int] | None = None) -> None:
    """Reject what safe_load would accept silently: duplicate keys and absurd nesting.
    Each node is visited once, so aliases (``*a``) cannot make the walk explode."""
    seen = set() if seen is None else seen
    if id(node) in seen:
        return
    seen.add(id(node))
    if depth > _MAX_DEPTH:
        raise InputError(
            Problem(
                f"nested deeper than {_MAX_DEPTH} levels",
                source=source,
                line=node.start_mark.line + 1,
            )
        )
    if isinstance(node, yaml.MappingNode):
        keys: set[str] = set()
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode):
                if key.value in keys:
                    raise InputError(
                        Problem(
                            f"duplicate key {key.value!r}",
                            source=source,
                            line=key.start_mark.line + 1,
                            field=key.value,
                        )
                    )
                keys.add(key.value)
            _check_tree(value, source, depth + 1, seen)
    elif isinstance(node, yaml.SequenceNode):
        for item in node.value:
            _check_tree(item, source, depth + 1, seen)


SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def parse_yaml(text: str, source: str) -> YamlDocument:
    """Parse YAML text safely (no Python tags), keeping the node tree for line lookups;
    with libyaml's C parser where PyYAML has it (several times faster)."""
    loader = SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            _check_tree(root, source)
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "invalid YAML"
        if "tab character" in what:  # libyaml's words for it are hard to act on
            what = "tabs are not allowed for indentation; use spaces"
        if exc.context and exc.context_mark is not None and exc.context_mark is not mark:
            what = f"{what} ({exc.context} started at line {exc.context_mark.line + 1})"
        raise InputError(Problem(f"YAML: {what}", source=source, line=line)) from None
    except yaml.YAMLError as exc:
        raise InputError(Problem(f"YAML: {exc}", source=source)) from None
    except RecursionError:
        raise InputError(Problem("YAML nested too deeply", source=source)) from None
    finally:
        loader.dispose()
    return YamlDocument(source, data, root, text)


def read_yaml(path: Path) -> YamlDocument:
    """Read and parse a YAML file; a missing, unreadable, special (``/dev/zero``, a pipe)
    or oversized file is the user's error, refused before it is read."""
    return parse_yaml(read_text(path), str(path))


def read_text(path: Path) -> str:
    """A YAML file's text as ``read_yaml`` parses it (the same refusals)."""
    try:
        text = read_input(path, "yaml")
    except FileNotFoundError:
        raise InputError(Problem("file not found", source=str(path))) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(Problem(f"cannot read: {exc}", source=str(path))) from None
    # as text mode reads it: \r\n and \r are line ends
    return text.replace("\r\n", "\n").replace("\r", "\n")


# what marks each kind of avoidctl file, and the command that checks it
_KINDS = {"profile": ("relationships", "profiles"), "motion file": ("keyframes", "motions")}


def refuse_other_kind(doc: YamlDocument, kind: str) -> None:
    """A motion file given where a profile is expected (or the reverse) is said in one
    line, instead of a dozen unknown and missing keys."""
    mark = _KINDS[kind][0]
    if not isinstance(doc.data, dict) or mark in doc.data:
        return
    for other, (other_mark, command) in _KINDS.items():
        if other != kind and other_mark in doc.data:
            raise InputError(
                doc.problem((), f"this is a {other}, not a {kind}: try avoidctl {command} validate")
            )


def validate(model: type[M], doc: YamlDocument, data: Any | None = None) -> M:
    """Validate ``data`` (default: the document's own) and map errors to file lines."""
    payload = doc.data if data is None else data
    if not isinstance(payload, dict):
        raise InputError(doc.problem((), "expected a mapping of keys to values at the top"))
    try:
        return model.model_validate(payload)
    except ValidationError as exc:
        raise InputError(_problems(doc, exc.errors(), model)) from None
    except RecursionError:
        raise InputError(doc.problem((), "nested too deeply")) from None


def _problems(doc: YamlDocument, errors: list[Any], model: type[BaseModel]) -> list[Problem]:
    """One problem per error; an unknown key next to a missing one it resembles becomes a
    single "did you mean" (a typo such as ``tolernace`` for ``tolerance``), and any other
    unknown key is told the known key it most resembles (a ``--set`` typo)."""
    import difflib

    located = [(_clean_loc(e["loc"]), e) for e in errors]
    missing = [loc for loc, e in located if e["type"] == "missing" and loc]
    meant: dict[tuple[int | str, ...], str] = {}
    paired: set[tuple[int | str, ...]] = set()
    for loc, e in located:
        if e["type"] == "extra_forbidden" and loc:
            names = [str(m[-1]) for m in missing if m[:-1] == loc[:-1] and m not in paired]
            close = difflib.get_close_matches(str(loc[-1]), names, n=1)
            if close:
                meant[loc] = close[0]
                paired.add((*loc[:-1], close[0]))
    problems = []
    for loc, e in located:
        if loc in meant:
            problems.append(doc.problem(loc, f"unknown key (did you mean {meant[loc]!r}?)"))
        elif e["type"] == "extra_forbidden" and loc:
            known = _fields_at(model, loc[:-1])
            close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}?" if close else "check its spelling"
            problems.append(doc.problem(loc, f"unknown key ({hint})"))
        elif loc not in paired or e["type"] != "missing":
            problems.append(doc.problem(loc, _describe(e)))
    return problems


def _fields_at(model: type[BaseModel], loc: tuple[int | str, ...]) -> list[str]:
    """The keys the model takes at ``loc`` (through nested models, lists and optionals)."""
    import typing

    here: type[BaseModel] = model
    for part in loc:
        if isinstance(part, int):
            continue  # an item of a list or tuple: the same element model
        field = here.model_fields.get(part)
        if field is None:
            return []
        inner: type[BaseModel] | None = None
        todo: list[Any] = [field.annotation]
        while todo and inner is None:  # the model inside X | None, list[X], Annotated
            kind = todo.pop(0)
            if isinstance(kind, type) and issubclass(kind, BaseModel):
                inner = kind
            else:
                todo.extend(typing.get_args(kind))
        if inner is None:
            return []
        here = inner
    return list(here.model_fields)


def _clean_loc(loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
    # pydantic adds the tag of a union member ("function-after[...]", "tuple[...]") to loc
    return tuple(
        p for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function")))
    )


def _describe(error: Any) -> str:
    kind = error["type"]
    if kind == "extra_forbidden":
        return "unknown key (check its spelling)"
    if kind == "missing":
        last = error["loc"][-1] if error["loc"] else None
        if isinstance(last, int):
            return f"too few values: item {last + 1} is missing"
        return "required key is missing"
    message = str(error["msg"]).removeprefix("Value error, ")
    if "input" in error and kind not in ("model_type", "dict_type"):
        got = error["input"]
        if isinstance(got, (int, float, str, bool)) or got is None:
            message = f"{message}, got {got!r}"
        if kind == "string_type" and (isinstance(got, bool) or got is None):
            # YAML 1.1: yes/no/on/off are booleans, ~ and null nothing
            message += (
                " (YAML reads yes, no, on, off as true or false, ~ and null as nothing: quote it)"
            )
    return message
