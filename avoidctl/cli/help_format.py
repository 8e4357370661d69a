"""The root group that keeps Python types out of every command's help: typer writes a
parameter's Python type into it (`--duration <float range>`, `LOG <list[Path]>`), and
usage lines as `{LOG}`; these give every parameter a plain metavar instead."""

from pathlib import Path
from typing import Any, get_args

from typer.core import TyperArgument, TyperGroup, TyperOption

from avoidctl.cli.options import RELATIONSHIP_METAVAR, complete_relationship


class PlainHelpGroup(TyperGroup):
    """The root group. typer writes a parameter's Python type into the help (`--duration
    <float range>`, `LOG <list[Path]>`); once it has built the whole tree, this gives every
    parameter a plain metavar, so that no command's help shows one, whoever wrote it."""

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        _plain_metavars(self)


class _PlainArgument(TyperArgument):
    """An argument that shows its metavar alone: typer adds the type after it even when
    there is a metavar, with no setting to turn that off."""

    def display_type_rich(self, ctx: Any) -> str | None:
        return None

    def _usage_display_name(self) -> str:
        """``LOG`` in the usage line, as click writes a required argument (typer's own
        usage writes ``{LOG}``); an optional one in brackets."""
        name = str(self.metavar or self.name).upper()
        name = name if self.required else f"[{name}]"
        return name + ("..." if self.nargs != 1 else "")


PLAIN_TYPES: dict[Any, str] = {int: "N", float: "NUMBER", Path: "PATH"}


def _plain_metavars(group: TyperGroup) -> None:
    """The group's parameters and those of every command under it."""
    for param in group.params:
        _plain(param)
    for command in group.commands.values():
        if isinstance(command, TyperGroup):
            _plain_metavars(command)
        else:
            for param in command.params:
                _plain(param)


def _plain(param: object) -> None:
    if isinstance(param, TyperArgument):
        param.metavar = param.metavar or param.name.upper()
        param.__class__ = _PlainArgument
    elif isinstance(param, TyperOption) and not (param.is_flag or param.count):
        param.metavar = param.metavar or _plain_metavar(param)
        if param.metavar == RELATIONSHIP_METAVAR:  # a name or a number: names complete
            param._custom_shell_complete = complete_relationship


def _plain_metavar(option: TyperOption) -> str:
    """A metavar from what the option takes: its values, or PATH, N, NUMBER, TEXT."""
    described = option.type_descriptor
    if described.choices:
        return "|".join(str(getattr(c, "value", c)) for c in described.choices)
    taken = get_args(described.annotation)[0] if described.is_list else described.annotation
    return PLAIN_TYPES.get(taken, "TEXT")
