"""`avoidctl people`: the long-term strain remembered per person (`run --person ID`)."""

import json
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Annotated, Any

import typer

from avoidctl.cli.options import JsonOpt, console, usage_error

if TYPE_CHECKING:
    from avoidctl.config.people import Person

people_app = typer.Typer(
    help="The long-term strain each person left (run --person ID): list, show, forget. "
    "IDs only, no names; kept in the user data folder (AVOIDCTL_DATA_DIR overrides it).",
    no_args_is_help=True,
)

IdArg = Annotated[str, typer.Argument(metavar="ID", help="A person ID, as given to --person.")]


def _row(person: "Person", now: datetime) -> dict[str, Any]:
    return {
        "id": person.id,
        "strain_now": person.strain_at(now),
        "strain_at_last_run": person.strain,
        "last_run_ended_at": person.updated_at,
        "half_life_s": person.half_life_s,
        "runs": person.runs,
    }


def _table(rows: list[dict[str, Any]]) -> None:
    from rich.table import Table

    table = Table("id", "strain now (s)", "at last run (s)", "last run ended", "runs")
    for row in rows:
        table.add_row(
            row["id"],
            f"{row['strain_now']:.1f}",
            f"{row['strain_at_last_run']:.1f}",
            row["last_run_ended_at"],
            str(row["runs"]),
        )
    console().print(table)


@people_app.command("list", short_help="List the people remembered and their strain now.")
def people_list(as_json: JsonOpt = False) -> None:
    """List every person remembered: their strain now (decayed since their last run)."""
    from avoidctl.config import people

    now = datetime.now(UTC)
    rows = [_row(p, now) for p in people.everyone()]
    if as_json:
        print(json.dumps(rows))
        return
    if not rows:
        print(f"nobody is remembered yet ({people.people_dir()})")
        return
    _table(rows)


@people_app.command("show", short_help="Show one person's strain.")
def people_show(person_id: IdArg, as_json: JsonOpt = False) -> None:
    """Show one person's strain: as their last run left it, and decayed to now."""
    from avoidctl.config import people

    found = people.find(people.check_id(person_id, "ID"))
    if found is None:
        raise usage_error(f"nobody with ID {person_id} is remembered (see `avoidctl people list`)")
    row = _row(found, datetime.now(UTC))
    if as_json:
        print(json.dumps(row))
        return
    _table([row])


@people_app.command("forget", short_help="Forget a person: their next run starts afresh.")
def people_forget(person_id: IdArg) -> None:
    """Remove what is kept of a person; their next run starts with no strain."""
    from avoidctl.config import people
    from avoidctl.records.person_lock import person_lock

    with person_lock(people.check_id(person_id, "ID")):  # not while a run has them
        if not people.forget(person_id):
            raise usage_error(
                f"nobody with ID {person_id} is remembered (see `avoidctl people list`)"
            )
    print(f"forgot {person_id}")
