"""Calibration measurements recorded as CSV tables: the ultrasonic sensor's raw readings
at known distances (``calibrate sensor --from-csv``) and the IR sensor's voltages
(``calibrate ir``), each row checked at its line."""

from __future__ import annotations

import math
from pathlib import Path

from avoidctl.config.calibration import Station
from avoidctl.config.ir_curve import MAX_V
from avoidctl.errors import InputError, Problem
from avoidctl.records.csvfile import named_cells


def stations_from_csv(path: Path) -> list[Station]:
    """Recorded pairs: columns true_cm and raw_cm (a blank raw_cm is a dropout)."""
    stations: dict[float, Station] = {}
    for line, (true_cell, raw_cell) in named_cells(path, ("true_cm", "raw_cm")):
        try:
            true = float(true_cell)
            raw = float(raw_cell) if raw_cell else None
        except ValueError:
            raise InputError(
                Problem("expected numbers", source=str(path), line=line, field="true_cm, raw_cm")
            ) from None
        stations.setdefault(true, Station(true)).raw.append(raw)
    return list(stations.values())


def pairs_from_csv(path: Path) -> list[tuple[float, float]]:
    """Recorded pairs: columns true_cm and volts (the sketch's output after 'v')."""
    pairs = []
    for line, (true_cell, volts_cell) in named_cells(path, ("true_cm", "volts")):
        try:
            true_cm, volts = float(true_cell), float(volts_cell)
        except ValueError:
            true_cm = volts = math.nan
        if not (math.isfinite(true_cm) and true_cm > 0 and 0 <= volts <= MAX_V):
            raise InputError(
                Problem(
                    f"expected a true distance > 0 cm and a voltage of 0-{MAX_V:g} V "
                    "(are the columns swapped?)",
                    source=str(path),
                    line=line,
                    field="true_cm, volts",
                )
            )
        pairs.append((true_cm, volts))
    return pairs
