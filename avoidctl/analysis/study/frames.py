"""``study export --frames FILE``: every frame of every trial in one long table, keyed by
the trial, as CSV or parquet by the file's extension (its rows the trial's replay used)."""

from __future__ import annotations

import csv
import io
import itertools
from pathlib import Path
from typing import Any

from avoidctl.config.study import LoadedStudy
from avoidctl.config.study_codebook import KEYS
from avoidctl.errors import InputError, Problem, require_extra
from avoidctl.records.frame_log import torn_end, whole_lines, whole_output

FRAME_FORMATS = (".csv", ".parquet")


def check_frames(path: Path) -> None:
    """``--frames`` names its format by its extension: .csv, or .parquet (pyarrow, of the
    ``study`` extra, there before anything is written)."""
    if path.suffix.lower() not in FRAME_FORMATS:
        raise InputError(
            Problem(
                f"{path.suffix or 'no extension'}: --frames writes .csv or .parquet, by the "
                "file's extension",
                source=str(path),
                field="--frames",
            )
        )
    if path.suffix.lower() == ".parquet":
        require_extra("study", "--frames FILE.parquet")


def whole_frames(log: Path) -> tuple[list[str], list[list[str]]]:
    """A log's header and its whole rows: those before a row torn or cut (the rows the
    trial's replay used; the table's ``problem`` says which)."""
    torn = torn_end(log)
    with log.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle if torn is None else whole_lines(handle))
        header = next(reader, [])
        rows = list(itertools.takewhile(lambda row: len(row) == len(header), reader))
    return header, rows


def write_frames(loaded: LoadedStudy, table: list[dict[str, Any]], out: Path) -> None:
    """Every logged frame of every attempt in one long table, keyed by participant,
    position, condition and attempt: CSV, or parquet (pyarrow) by the file's extension. A
    torn row is not a frame: the whole rows before it are."""
    logs = [(row, *whole_frames(loaded.folder / row["log"])) for row in table]
    if not logs:
        raise InputError(Problem("no trial has been run yet", source=str(loaded.data_dir)))
    keys = [column.name for column in KEYS]
    if out.suffix.lower() == ".csv":
        names = [*keys, *dict.fromkeys(name for _, header, _ in logs for name in header)]
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(names)
        for row, header, frames in logs:
            for frame in frames:
                cells = {**{k: row[k] for k in keys}, **dict(zip(header, frame, strict=True))}
                writer.writerow([cells.get(name, "") for name in names])
        with whole_output(out) as handle:
            handle.write(buffer.getvalue().encode())
        return
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    tables = []
    for row, header, frames in logs:
        text = io.StringIO()
        csv.writer(text, lineterminator="\n").writerows([header, *frames])
        one = pacsv.read_csv(
            io.BytesIO(text.getvalue().encode()),
            convert_options=pacsv.ConvertOptions(strings_can_be_null=True),
        )
        for i, name in enumerate(keys):
            one = one.add_column(i, name, pa.array([row[name]] * one.num_rows))
        tables.append(one)
    with whole_output(out) as handle:
        pq.write_table(pa.concat_tables(tables, promote_options="default"), handle)
