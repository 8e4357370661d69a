"""Sensor calibration: distance = scale * raw + offset, fitted robustly by least squares.

Zeros, spikes and dropouts must not spoil a fit: readings outside the sensor's range
(2-450 cm) are dropped, and at each true distance readings far from that distance's
median (more than 3 median absolute deviations, or 1 cm) are dropped as outliers. A fit
needs valid readings at two distances at least.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from avoidctl.config import library
from avoidctl.errors import InputError, Problem

SENSOR_MIN_CM = 2.0
SENSOR_MAX_CM = 450.0


@dataclass
class Station:
    """The readings taken with the object held at one true distance."""

    true_cm: float
    raw: list[float | None] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def valid(self) -> list[float]:
        values = [r for r in self.raw if r is not None and SENSOR_MIN_CM <= r <= SENSOR_MAX_CM]
        if len(values) < 2:
            return values
        mid = statistics.median(values)
        spread = max(3 * statistics.median(abs(v - mid) for v in values), 1.0)
        return [v for v in values if abs(v - mid) <= spread]

    @property
    def dropouts(self) -> int:
        return sum(1 for r in self.raw if r is None)

    def summary(self) -> dict[str, Any]:
        valid = self.valid
        return {
            "true_cm": self.true_cm,
            "samples": len(self.raw),
            "valid": len(valid),
            "dropouts": self.dropouts,
            "mean_cm": statistics.fmean(valid) if valid else None,
            "std_cm": statistics.pstdev(valid) if len(valid) > 1 else None,
            "rate_hz": len(self.raw) / self.seconds if self.seconds > 0 else None,
        }


@dataclass(frozen=True)
class Calibration:
    scale: float
    offset_cm: float
    residual_cm: dict[str, float]
    samples: int
    dropouts: int
    sensor: str | None = None

    def as_json(self) -> dict[str, Any]:
        return {
            "scale": self.scale,
            "offset_cm": self.offset_cm,
            "residual_cm": self.residual_cm,
            "samples": self.samples,
            "dropouts": self.dropouts,
            "sensor": self.sensor,
        }


def fit(stations: list[Station], sensor: str | None = None) -> Calibration:
    used = [s for s in stations if s.valid]
    if len(used) < 2:
        raise InputError(
            f"a fit needs valid readings at two distances at least; got {len(used)} "
            f"({', '.join(f'{s.true_cm:g} cm: {len(s.valid)} valid' for s in stations) or 'none'})"
        )
    pairs = [(raw, s.true_cm) for s in used for raw in s.valid]
    xs = [p[0] for p in pairs]
    ys = [p[1] for p in pairs]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        raise InputError(
            "the readings do not vary with distance: is the sensor pointed at the object?"
        )
    scale = sum((x - mx) * (y - my) for x, y in pairs) / sxx
    offset = my - scale * mx
    residual = {
        f"{s.true_cm:g}": s.true_cm - (scale * statistics.fmean(s.valid) + offset) for s in used
    }
    samples = sum(len(s.raw) for s in stations)
    return Calibration(scale, offset, residual, samples, sum(s.dropouts for s in stations), sensor)


def stations_from_csv(path: Path) -> list[Station]:
    """Recorded pairs: columns true_cm and raw_cm (a blank raw_cm is a dropout)."""
    import csv

    try:
        handle = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise InputError(Problem(f"cannot read: {exc.strerror}", source=str(path))) from None
    stations: dict[float, Station] = {}
    with handle:
        reader = csv.DictReader(handle)
        names = [n.strip().lower() for n in reader.fieldnames or []]
        if "true_cm" not in names or "raw_cm" not in names:
            raise InputError(
                Problem("expected the columns true_cm and raw_cm", source=str(path), line=1)
            )
        for row in reader:
            cells = {k.strip().lower(): (v or "").strip() for k, v in row.items() if k}
            try:
                true = float(cells["true_cm"])
                raw = float(cells["raw_cm"]) if cells["raw_cm"] else None
            except ValueError:
                raise InputError(
                    Problem(
                        "expected numbers",
                        source=str(path),
                        line=reader.line_num,
                        field="true_cm, raw_cm",
                    )
                ) from None
            stations.setdefault(true, Station(true)).raw.append(raw)
    return list(stations.values())


def default_path(sensor_serial: str | None) -> Path:
    return library.config_dir() / "calibration" / f"{sensor_serial or 'default'}.json"


def save(calibration: Calibration, path: Path) -> None:
    data = {**calibration.as_json(), "created_at": datetime.now(UTC).isoformat()}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)


def load(path: Path) -> Calibration:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return Calibration(
            float(data["scale"]),
            float(data["offset_cm"]),
            {str(k): float(v) for k, v in data.get("residual_cm", {}).items()},
            int(data.get("samples", 0)),
            int(data.get("dropouts", 0)),
            data.get("sensor"),
        )
    except FileNotFoundError:
        raise InputError(
            Problem("file not found", source=str(path), field="--calibration")
        ) from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(
            Problem(f"not a calibration file: {exc}", source=str(path), field="--calibration")
        ) from None


def find_for(sensor_serial: str | None) -> Path | None:
    """The saved calibration of this sensor, else the default one, else None."""
    for path in (default_path(sensor_serial), default_path(None)):
        if path.is_file():
            return path
    return None
