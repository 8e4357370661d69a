"""`avoidctl profiles`: list, show, check, draw and create personality profiles."""

import itertools
import json
from pathlib import Path
from typing import Annotated

import typer

from avoidctl.cli.options import JsonOpt, ProfileArg, SetOpt, console, load_setup, validate_each
from avoidctl.step.names import RelationshipChoice

profiles_app = typer.Typer(
    help="List, show, check and create personality profiles.", no_args_is_help=True
)


@profiles_app.command("list", short_help="List the profiles you can name, and where from.")
def profiles_list(as_json: JsonOpt = False) -> None:
    """List the profiles that can be named, the first found in the search order winning."""
    from avoidctl.config import library
    from avoidctl.config.yamlfile import read_yaml
    from avoidctl.errors import InputError

    rows = []
    for entry in library.entries("personalities"):
        try:
            data = read_yaml(entry.path).data
            description = str(data.get("description", "")) if isinstance(data, dict) else ""
        except InputError:
            description = "(unreadable: run `avoidctl profiles validate`)"
        rows.append(
            {"name": entry.name, "description": description.strip(), "path": str(entry.path)}
        )
    if as_json:
        print(json.dumps(rows))
        return
    from rich.table import Table

    table = Table("name", "description", "path")
    for row in rows:
        table.add_row(row["name"], row["description"], row["path"])
    console().print(table)


@profiles_app.command("show", short_help="Show a profile resolved: a, b, decays, envelope.")
def profiles_show(
    name: ProfileArg = "default",
    set_: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show a profile resolved: a and b fitted, decays filled in, the safety envelope."""
    from avoidctl.config.profile import resolved

    data = resolved(load_setup(name, set_).loaded)
    if as_json:
        print(json.dumps(data))
        return
    from avoidctl.cli.display import print_profile

    print_profile(console(), data)


@profiles_app.command("validate", short_help="Check profile files, each problem with its line.")
def profiles_validate(
    files: Annotated[
        list[Path], typer.Argument(metavar="FILE", help="Profile YAML files to check.")
    ],
) -> None:
    """Check profile files; print every problem with its file, line and field (exit 2 if any)."""
    from avoidctl.config.pipeline import load

    validate_each(files, lambda path: load(str(path)))


@profiles_app.command("curves", short_help="Draw the paper's Fig. 1: n against distance.")
def profiles_curves(
    name: ProfileArg = "default",
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG, SVG or PDF to write.")] = Path(
        "curves.png"
    ),
    set_: SetOpt = None,
    closeness_steps: Annotated[
        int,
        typer.Option(
            "--closeness-steps",
            min=0,
            max=50,
            help="Also draw this many curves between each two neighbouring relationships, "
            "evenly spaced in closeness: the continuous family (0: the four alone).",
        ),
    ] = 0,
) -> None:
    """Draw the paper's Fig. 1: momentary dislike against distance for each relationship,
    with Hall's zones, the sensor's range and each personal-space cut-off (plot extra);
    with --closeness-steps, the blends between them (n geometric, cut-off linear)."""
    from avoidctl.analysis.figures.curves import curves_figure
    from avoidctl.analysis.figures.output import check_output, save
    from avoidctl.config.closeness import relationship_at
    from avoidctl.config.relationship import scale

    check_output(out)
    p = load_setup(name, set_).loaded.profile
    curves = []
    for at, rel in scale(p.relationships):
        a, b = p.relationships.get(rel).curve()
        label = f"{rel.value}, closeness {at:.3g}"
        curves.append((label, a, b, p.relationships.get(rel).personal_space_cm))
    family = []
    for (low, _), (high, _) in itertools.pairwise(scale(p.relationships)):
        for k in range(1, closeness_steps + 1):
            c = low + (high - low) * k / (closeness_steps + 1)
            r = relationship_at(p, RelationshipChoice(closeness=c))
            family.append((c, *r.curve(), r.personal_space_cm))
    title = f"momentary dislike n = a·exp(b·d), profile {p.name}"
    save(curves_figure(curves, (p.clamp.min_cm, p.clamp.max_cm), title, family), out)
    print(f"wrote {out}")


@profiles_app.command("schema", short_help="Print the JSON Schema of profiles.")
def profiles_schema() -> None:
    """Print the profile JSON Schema (for editors: `# yaml-language-server: $schema=...`)."""
    from avoidctl.config.profile import profile_schema

    print(json.dumps(profile_schema(), indent=2))


@profiles_app.command("new", short_help="Copy the default profile to personalities/NAME.")
def profiles_new(
    name: Annotated[str, typer.Argument(help="Name of the new profile (a file NAME.yaml).")],
    folder: Annotated[Path, typer.Option("--dir", metavar="DIR", help="Where to write it.")] = Path(
        "personalities"
    ),
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Copy the default profile, comments and all, to ./personalities/NAME.yaml to edit."""
    from avoidctl.config.profile_new import new_profile

    path = new_profile(name, folder, force=force)
    print(f"wrote {path}; edit it, then: avoidctl profiles validate {path}")
