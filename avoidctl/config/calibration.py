"""Sensor calibration: distance = scale * raw + offset, fitted robustly by least squares.

Zeros, spikes and dropouts must not spoil a fit: readings outside the sensor's range
(2-450 cm) are dropped, and at each true distance readings far from that distance's
median (more than 3 median absolute deviations, or 1 cm) are dropped as outliers. A fit
needs valid readings at two distances at least, and is saved only when it is plausible
for an HC-SR04 (``implausible``); a saved one is checked again whenever it is loaded.
"""

from __future__ import annotations

import json
import math
import os
import re
import statistics
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from avoidctl.config import library
from avoidctl.config.input_files import read_input
from avoidctl.errors import InputError, Problem

SENSOR_MIN_CM = 2.0
SENSOR_MAX_CM = 450.0

# What a fit of an HC-SR04 may be and still be saved without --force. The sensor times an
# echo at an assumed speed of sound: the air's temperature (-10..40 °C) moves the true
# speed by about ±5 %, and sketches round the divisor differently (57, 58, 58.3), so a
# scale beyond 0.8..1.25 is no sensor's error but another unit (inches), pairs mixed up,
# or an echo off something else. The offset is the distance between where the readings
# start (the sensor's front) and where the true distances were measured from, and the
# sensor's own bias of about a centimetre: more than 5 cm means the distances were
# measured from elsewhere. The residuals are those of the distances' means, which the
# sensor's 0.3 cm resolution and ±1 cm accuracy keep well under 2 cm (RMS): more means
# the object was held at another distance than said, or the sensor saw past it.
SCALE_RANGE = (0.8, 1.25)
MAX_OFFSET_CM = 5.0
MAX_RMS_RESIDUAL_CM = 2.0
LEGACY_NAME = "default.json"  # the one file an older avoidctl kept for any sensor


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
    sensor: str | None = None  # the USB serial number
    port: str | None = None

    def as_json(self) -> dict[str, Any]:
        return {
            "scale": self.scale,
            "offset_cm": self.offset_cm,
            "residual_cm": self.residual_cm,
            "samples": self.samples,
            "dropouts": self.dropouts,
            "sensor": self.sensor,
            "port": self.port,
        }

    @property
    def usable(self) -> bool:
        """What ``load`` accepts of it: a positive, finite scale and a finite offset."""
        return math.isfinite(self.offset_cm) and math.isfinite(self.scale) and self.scale > 0

    @property
    def rms_residual_cm(self) -> float:
        values = list(self.residual_cm.values())
        return math.sqrt(statistics.fmean(v * v for v in values)) if values else 0.0

    def figures(self) -> str:
        """The fit in one line: the formula, each distance's residual and their RMS."""
        residuals = ", ".join(f"{v:+.2f} cm at {k} cm" for k, v in self.residual_cm.items())
        return (
            f"{formula(self.scale, self.offset_cm)}; residuals {residuals or '-'} "
            f"(RMS {self.rms_residual_cm:.2f} cm)"
        )


def formula(scale: float, offset_cm: float) -> str:
    sign = "-" if offset_cm < 0 else "+"
    return f"distance = {scale:.6g} * raw {sign} {abs(offset_cm):.4g} cm"


def describe(active: Mapping[str, Any] | None) -> str:
    """A run's calibration as its sidecar records it ({path, scale, offset_cm}), in words."""
    if not active:
        return "none"
    return f"{active['path']} ({formula(active['scale'], active['offset_cm'])})"


def implausible(calibration: Calibration, source: str | None = None) -> list[Problem]:
    """What makes a fit unlike any HC-SR04's (see SCALE_RANGE and the limits beside it)."""
    lo, hi = SCALE_RANGE
    rms = calibration.rms_residual_cm
    found = []
    if not lo <= calibration.scale <= hi:  # NaN too
        found.append(
            Problem(
                f"{calibration.scale:.4g} is outside {lo:g}..{hi:g} (another unit, or pairs "
                "mixed up?)",
                source=source,
                field="scale",
            )
        )
    if not abs(calibration.offset_cm) <= MAX_OFFSET_CM:
        found.append(
            Problem(
                f"{calibration.offset_cm:+.6g} cm is more than {MAX_OFFSET_CM:g} cm from 0 "
                "(were the distances measured from the sensor's front?)",
                source=source,
                field="offset_cm",
            )
        )
    if not rms <= MAX_RMS_RESIDUAL_CM:
        found.append(
            Problem(
                f"RMS {rms:.2f} cm is over {MAX_RMS_RESIDUAL_CM:g} cm (the object held at "
                "another distance than said, or an echo from something behind it?)",
                source=source,
                field="residual_cm",
            )
        )
    return found


def applied(path: Path, force: bool) -> tuple[Calibration, list[Problem]]:
    """A calibration file to apply (``run``, ``replay``): loaded and held to the rules a
    fit must meet to be saved (``implausible``), so a scale of 1000 never moves a robot.
    Refused unless ``force``; then what is wrong with it, for the warning and the record."""
    found = load(path)
    problems = implausible(found, str(path))
    if problems and not force:
        raise InputError(
            [
                *problems,
                Problem(
                    f"{formula(found.scale, found.offset_cm)}: not applied; calibrate the sensor "
                    "again (avoidctl calibrate sensor), or give --force-calibration to apply it "
                    "anyway",
                    source=str(path),
                ),
            ]
        )
    return found, problems


def fit(stations: list[Station], sensor: str | None = None, port: str | None = None) -> Calibration:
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
    dropouts = sum(s.dropouts for s in stations)
    return Calibration(scale, offset, residual, samples, dropouts, sensor, port)


def folder() -> Path:
    return library.config_dir() / "calibration"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "unnamed"


def default_path(serial_number: str | None, port: str) -> Path:
    """Where a sensor's calibration is kept: by its USB serial number, or, for a sensor
    without one (many clones, a pseudo-terminal, a URL), by its port."""
    name = _safe(serial_number) if serial_number else f"port-{_safe(port)}"
    return folder() / f"{name}.json"


def find_for(
    serial_number: str | None, port: str, notify: Callable[[str], None] | None = None
) -> Path | None:
    """The saved calibration of this sensor, or None. Never another sensor's: the
    ``default.json`` an older avoidctl kept for every sensor without a serial number is
    not applied; ``notify`` is told how to make it this sensor's when it is there."""
    path = default_path(serial_number, port)
    if path.is_file():
        return path
    legacy = folder() / LEGACY_NAME
    if notify is not None and legacy.is_file():
        notify(
            f"{legacy} (an older avoidctl's, for any sensor without a USB serial number) is "
            f"no longer applied to every sensor, so the sensor is not calibrated; if it is "
            f"this sensor's, rename it to {path}, or give --calibration {legacy}"
        )
    return None


def serial_number_of(port: str) -> str | None:
    """The USB serial number of the device at ``port`` (its path, or a link to it such as
    /dev/serial/by-id/...), or None: a pseudo-terminal, a URL, a device without one."""
    if "://" in port:
        return None
    from serial.tools import list_ports

    real = os.path.realpath(port)
    for info in list_ports.comports():
        if os.path.realpath(info.device) == real:
            return info.serial_number or None
    return None


def save(calibration: Calibration, path: Path) -> None:
    data = {**calibration.as_json(), "created_at": datetime.now(UTC).isoformat()}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)


def load(path: Path) -> Calibration:
    """A saved calibration, checked: a scale that is not a positive finite number, an
    offset that is not finite, a field missing or of the wrong type is refused, naming
    the file and the field (a file written by hand, or damaged)."""
    source = str(path)
    try:
        data = json.loads(read_input(path, "record"))
    except FileNotFoundError:
        raise InputError(Problem("file not found", source=source, field="--calibration")) from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSON errors too
        raise InputError(
            Problem(f"not a calibration file: {exc}", source=source, field="--calibration")
        ) from None
    if not isinstance(data, dict):
        raise InputError(
            Problem(
                "not a calibration file: expected a JSON object with scale and offset_cm",
                source=source,
            )
        )
    residual = data.get("residual_cm", {})
    if not isinstance(residual, dict):
        raise InputError(Problem("expected an object {distance: cm}", source, field="residual_cm"))
    return Calibration(
        _number(data, "scale", source, positive=True),
        _number(data, "offset_cm", source),
        {str(k): _number(residual, k, source, where="residual_cm.") for k in residual},
        int(_number(data, "samples", source, count=True)),
        int(_number(data, "dropouts", source, count=True)),
        _text(data, "sensor", source),
        _text(data, "port", source),
    )


def _number(
    data: dict[str, Any],
    key: str,
    source: str,
    *,
    positive: bool = False,
    count: bool = False,
    where: str = "",
) -> float:
    """``data[key]``, a finite number (positive, or a whole count >= 0, when asked);
    a count may be left out (0)."""
    if key not in data and count:
        return 0
    value = data.get(key)
    if key not in data:
        problem = "missing: a calibration file holds scale and offset_cm"
    elif isinstance(value, bool) or not isinstance(value, int | float):
        problem = f"expected a number, got {json.dumps(value)}"
    elif not math.isfinite(value) or (positive and value <= 0):
        problem = f"expected a {'positive ' if positive else ''}finite number, got {value!r}"
    elif count and (value < 0 or value != int(value)):
        problem = f"expected a whole count >= 0, got {value!r}"
    else:
        return float(value)
    raise InputError(Problem(problem, source=source, field=f"{where}{key}"))


def _text(data: dict[str, Any], key: str, source: str) -> str | None:
    value = data.get(key)
    if value is not None and not isinstance(value, str):
        raise InputError(
            Problem(f"expected text or null, got {json.dumps(value)}", source=source, field=key)
        )
    return value
