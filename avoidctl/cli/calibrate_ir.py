"""`avoidctl calibrate sensor --ir`: the Sharp IR sensor's power law, fitted from recorded
(true distance, volts) pairs and printed as the constants of firmware/hcsr04_ir."""

import json
from pathlib import Path

from avoidctl.cli.options import usage_error


def calibrate_ir(from_csv: Path | None, as_json: bool) -> None:
    """Fit distance = k * volts^p and print it, with the sketch's two lines to change."""
    from avoidctl.config.ir_curve import fit_ir
    from avoidctl.records.calibration_tables import pairs_from_csv

    if from_csv is None:
        raise usage_error(
            "--ir fits recorded pairs: give --from-csv FILE with the columns true_cm and volts "
            "(send 'v' to firmware/hcsr04_ir: it then prints the Sharp's volts)"
        )
    curve = fit_ir(pairs_from_csv(from_csv), str(from_csv))
    if as_json:
        points = [{"true_cm": d, "volts": v} for d, v in curve.points]
        fit = {"k": curve.k, "p": curve.p, "rms_residual_cm": curve.rms_residual_cm}
        print(json.dumps({**fit, "points": points}))
        return
    for true_cm, volts in curve.points:
        print(f"{true_cm:g} cm: {volts:.3f} V -> {curve.distance_cm(volts):.1f} cm")
    print(f"distance = {curve.k:.4g} * volts^{curve.p:.4g} cm")
    print(f"  RMS residual: {curve.rms_residual_cm:.2f} cm")
    print("In firmware/hcsr04_ir/hcsr04_ir.ino, set:")
    for line in curve.sketch_lines():
        print(f"  {line}")
