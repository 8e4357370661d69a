"""The baselines bench/run.py times avoidctl against, each a script run as its own process
(``python -c SCRIPT ARGS``) or, for the in-process figures, its function called.

Each computes what avoidctl computes for the default profile (median window 1, no
approach term, refire): the clamp, the hold of a missing reading, n, s, the phases and
the avoidance windows (their length from the motion's speed at the intensity), and
prints the same summary, to the byte. They are handed the profile's numbers as JSON
(bench/run.py's ``settings``), so they read no YAML.
"""

from __future__ import annotations

import importlib.util

# The plainest stdlib loop: csv, then one for loop over the rows.
REPLAY_STDLIB = r"""
import csv, json, math, sys

def summary(log, config):
    p = json.loads(config)
    a, b, c, space = p["a"], p["b"], p["decay"], p["personal_space_cm"]
    tol, emax, floor = p["tolerance"], p["max_dislike"], p["idle_floor"]
    lo, below, hi, above = p["min_cm"], p["below_min_cm"], p["max_cm"], p["above_max_cm"]
    hold, gone = p["hold_frames"], p["missing_cm"]
    vmin, vmax, gain, cap = p["speed_min"], p["speed_max"], p["speed_gain"], p["speed_cap"]
    total = p["total_s"]
    s = top = 0.0
    held, run, until, frame, blanks = None, 0, 0, 0, 0
    counts, fired, first_t, t = [0, 0, 0], [], None, 0.0
    with open(log, newline="", encoding="utf-8-sig") as handle:
        rows = csv.reader(handle)
        names = [h.strip().lower() for h in next(rows)]
        di = names.index("distance_cm")
        ti = names.index("time_s") if "time_s" in names else None
        one = len(names) == 1
        for row in rows:
            if not row:  # a blank cell of a one-column log, unless no reading follows
                blanks += one
                continue
            for cell in [""] * blanks + [row[di]]:
                frame += 1
                t = float(row[ti]) if ti is not None else frame / 10
                first_t = t if first_t is None else first_t
                cell = cell.strip()
                if cell and cell.lower() != "none":
                    d = float(cell)
                    held = d = below if d < lo else above if d > hi else d
                    run = 0
                else:
                    run += 1
                    d = held if held is not None and run <= hold else gone
                n = a * math.exp(b * d) if d < space else 0.0
                s = n + c * s
                top = max(top, s)
                if frame < until:
                    counts[2] += 1
                elif s > tol:
                    level = min(s / emax, 1.0)
                    speed = max(1, min(round((vmin + (vmax - vmin) * level) * gain), cap))
                    until = frame + max(1, math.ceil(total / (speed / vmax) * 10 - 1e-9))
                    fired.append((frame, t, level, s))
                    counts[2] += 1
                else:
                    counts[1 if s > floor else 0] += 1
            blanks = 0
    frames = max(frame, 1)
    share = {name: (counts[i] if i < 3 else 0) / frames for i, name in enumerate(p["phases"])}
    motion = p["motion"]
    return json.dumps({
        **p["head"],
        "frames": frame,
        "duration_s": t - first_t + 1.0 / 10,
        "max_s": top,
        "phase_share": share,
        "first_avoid_frame": fired[0][0] if fired else None,
        "first_avoid_time_s": fired[0][1] if fired else None,
        "avoid_count": len(fired),
        "mean_intensity": sum(f[2] for f in fired) / len(fired) if fired else None,
        "endurance_share": share["endurance"],
        "avoidances": [
            {"frame": f, "time_s": ft, "motion": motion, "intensity": lv, "s": fs}
            for f, ft, lv, fs in fired
        ],
    })

def main():
    print(summary(sys.argv[1], sys.argv[2]))

main()
"""

# One numpy loop over the frames, every combination a lane of the vectors.
SWEEP_NUMPY = r"""
import csv, io, json, math, sys
import numpy as np

def texts(spec):
    key, _, values = spec.partition("=")
    start, stop, step = (float(x) for x in values.split(":"))
    count = math.floor((stop - start) / step + 1e-9) + 1
    values = [round(start + i * step, 12) for i in range(count)]
    return key, [str(int(v)) if v.is_integer() else repr(v) for v in values]

def rows(log, config, grid):
    p = json.loads(config)
    specs = json.loads(grid)[1::2]
    (k1, t1), (k2, t2) = texts(specs[0]), texts(specs[1])  # friend.tolerance, decay
    tol = np.repeat(np.array([float(x) for x in t1]), len(t2))
    decay = np.tile(np.array([float(x) for x in t2]), len(t1))
    floor = p["idle_fraction"] * tol
    emax, vmin, vmax = p["max_dislike"], p["speed_min"], p["speed_max"]
    gain, cap, total = p["speed_gain"], p["speed_cap"], p["total_s"]
    a, b, space = p["a"], p["b"], p["personal_space_cm"]
    lo, below, hi, above = p["min_cm"], p["below_min_cm"], p["max_cm"], p["above_max_cm"]
    ns, held, run = [], None, 0
    with open(log, newline="", encoding="utf-8-sig") as handle:
        reader = csv.reader(handle)
        di = [h.strip().lower() for h in next(reader)].index("distance_cm")
        for row in reader:
            cell = row[di].strip()
            if cell and cell.lower() != "none":
                d = float(cell)
                held = d = below if d < lo else above if d > hi else d
                run = 0
            else:
                run += 1
                d = held if held is not None and run <= p["hold_frames"] else p["missing_cm"]
            ns.append(a * math.exp(b * d) if d < space else 0.0)
    count = len(tol)
    s, until = np.zeros(count), np.zeros(count)
    first, fires = np.zeros(count, dtype=np.int64), np.zeros(count, dtype=np.int64)
    intensity_sum, endurance = np.zeros(count), np.zeros(count, dtype=np.int64)
    for t, n in enumerate(ns, start=1):
        s = n + decay * s
        free = until <= t
        fire = free & (s > tol)
        if fire.any():
            at = np.flatnonzero(fire)
            level = np.minimum(s[at] / emax, 1.0)
            raw = (vmin + (vmax - vmin) * np.minimum(level, 1.0)) * gain
            speed = np.maximum(1.0, np.minimum(np.rint(raw), cap))
            until[at] = t + np.maximum(1.0, np.ceil(total / (speed / vmax) * 10 - 1e-9))
            intensity_sum[at] += level
            fires[at] += 1
            first[at[first[at] == 0]] = t
        endurance += free & ~fire & (s > floor)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([k1, k2, "log", "first_avoid_frame", "avoid_count", "mean_intensity",
                     "endurance_share"])
    frames = max(len(ns), 1)
    i = 0
    for x in t1:
        for y in t2:
            k = int(fires[i])
            writer.writerow([x, y, log, int(first[i]) if first[i] else "", k,
                             repr(float(intensity_sum[i]) / k) if k else "",
                             repr(int(endurance[i]) / frames)])
            i += 1
    return out.getvalue()

def main():
    text = rows(sys.argv[1], sys.argv[2], sys.argv[3])
    with open(sys.argv[4], "w", newline="") as handle:
        handle.write(text)

main()
"""

# A minimal typer command that reads the same small file and prints a line of JSON.
TYPER_MIN = r"""
import json, typer
app = typer.Typer()
@app.command()
def replay(log: str) -> None:
    with open(log) as handle:
        print(json.dumps({"frames": sum(1 for _ in handle) - 1}))
app()
"""

# A compiled loop (numba) over the file's bytes: the readings of a time_s,distance_cm log
# with one decimal (m / 10**k is the correctly rounded float of the text, as float() is),
# n from a table made with math.exp, as avoidctl makes its own; with a second path, the
# frame columns through pyarrow's CSV writer (targets at neutral: no motion generator).
COMPILED = r"""
import json, math, sys
import numpy as np
from numba import njit

@njit(cache=True)
def parse(buf, out, missing):
    count, i, size, col, value, scale, seen, frac = 0, 0, len(buf), 0, 0, 0, False, False
    while buf[i] != 10:  # the header
        i += 1
    i += 1
    while i < size:
        ch = buf[i]
        if ch == 44 or ch == 10:
            if col == 1:
                if seen:
                    out[count] = value / 10.0 ** scale
                    missing[count] = False
                else:
                    out[count] = np.nan
                    missing[count] = True
                count += 1
            col = 0 if ch == 10 else col + 1
            value, scale, seen, frac = 0, 0, False, False
        elif col == 1:
            if ch == 46:
                frac = True
            else:
                value = value * 10 + (ch - 48)
                scale += frac
                seen = True
        i += 1
    return count

@njit(cache=True)
def step(d_in, missing, table, p, s_out, phase, fired_at, level_at):
    lo, below, hi, above, hold, gone, c, tol, emax, floor, vmin, vmax, gain, cap, total = p
    s, held, have, run, until, fires = 0.0, 0.0, False, 0, 0, 0
    for i in range(len(d_in)):
        frame = i + 1
        if not missing[i]:
            d = d_in[i]
            d = below if d < lo else above if d > hi else d
            held, have, run = d, True, 0
        else:
            run += 1
            d = held if have and run <= hold else gone
        s = table[int(round(d * 10))] + c * s
        s_out[i] = s
        if frame < until:
            phase[i] = 2
        elif s > tol:
            level = min(s / emax, 1.0)
            speed = max(1.0, min(np.rint((vmin + (vmax - vmin) * level) * gain), cap))
            until = frame + max(1, math.ceil(total / (speed / vmax) * 10 - 1e-9))
            fired_at[fires], level_at[fires] = i, level
            fires += 1
            phase[i] = 2
        else:
            phase[i] = 1 if s > floor else 0
    return fires

def main():
    log, p = sys.argv[1], json.loads(sys.argv[2])
    buf = np.fromfile(log, dtype=np.uint8)
    rows = int((buf == 10).sum())
    d, missing = np.empty(rows), np.empty(rows, dtype=np.bool_)
    count = parse(buf, d, missing)
    d, missing = d[:count], missing[:count]
    keys = np.arange(int(max(p["above_max_cm"], p["missing_cm"], p["max_cm"]) * 10) + 2)
    table = np.array([p["a"] * math.exp(p["b"] * (k / 10)) if k / 10 < p["personal_space_cm"]
                      else 0.0 for k in keys.tolist()])
    names = "min_cm below_min_cm max_cm above_max_cm hold_frames missing_cm decay tolerance"
    names += " max_dislike idle_floor speed_min speed_max speed_gain speed_cap total_s"
    consts = tuple(float(p[k]) for k in names.split())
    s, phase = np.empty(count), np.empty(count, dtype=np.int8)
    fired_at, level_at = np.empty(count, dtype=np.int64), np.empty(count)
    fires = step(d, missing, table, consts, s, phase, fired_at, level_at)
    fired_at, level_at = fired_at[:fires].tolist(), level_at[:fires].tolist()
    if len(sys.argv) > 3:
        import pyarrow as pa, pyarrow.csv as pcsv
        frames = np.arange(1, count + 1)
        names = ["phase", "intensity", *(f"target_j{j}" for j in range(1, 7)), "speed"]
        table = pa.table({"frame": frames, "time_s": frames / 10, "distance_raw_cm": d,
                          "s": s, **{k: np.zeros(count) for k in names}})
        pcsv.write_csv(table, sys.argv[3])
        return
    counts = np.bincount(phase, minlength=len(p["phases"])).tolist()
    frames, motion = max(count, 1), p["motion"]
    share = {name: counts[i] / frames for i, name in enumerate(p["phases"])}
    fired = [(i + 1, (i + 1) / 10, lv, float(s[i])) for i, lv in zip(fired_at, level_at)]
    print(json.dumps({
        **p["head"], "frames": count, "duration_s": count / 10 - 1 / 10 + 1.0 / 10,
        "max_s": max(0.0, float(s.max())), "phase_share": share,
        "first_avoid_frame": fired[0][0] if fired else None,
        "first_avoid_time_s": fired[0][1] if fired else None,
        "avoid_count": len(fired),
        "mean_intensity": sum(f[2] for f in fired) / len(fired) if fired else None,
        "endurance_share": share["endurance"],
        "avoidances": [{"frame": f, "time_s": t, "motion": motion, "intensity": lv, "s": v}
                       for f, t, lv, v in fired],
    }))

main()
"""


def have_compiled() -> bool:
    """numba and pyarrow, for the compiled baselines (not dependencies of avoidctl)."""
    return all(importlib.util.find_spec(name) for name in ("numba", "pyarrow"))
