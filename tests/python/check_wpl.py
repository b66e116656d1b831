#!/usr/bin/env python3
"""Independent check of antplan's QGC WPL 110 exports with pymavlink's own loader.

Usage: python3 tests/python/check_wpl.py DIR

DIR holds pairs NAME.waypoints + NAME.csv written by antplan for the same mission, e.g.

    antplan export missions/paper-30x30.yaml -o DIR/paper-30x30.waypoints
    antplan export missions/paper-30x30.yaml -o DIR/paper-30x30.csv

For every pair, pymavlink.mavwp.MAVWPLoader (the loader MAVProxy uses) must load the .waypoints file,
and its items must match the CSV rows one by one: count, seq, command, frame, and for rows with a
position the latitude, longitude and altitude; rows without one (DO_CHANGE_SPEED, RTL) must be 0, 0
in the WPL. Every line of the WPL must also have exactly 12 tab-separated columns (QGroundControl
splits on tabs only).

Exit status 0 when every pair matches, 1 otherwise (also when DIR holds no pair).
"""

import csv
import math
import sys
from pathlib import Path

from pymavlink import mavwp

CSV_HEADER = [
    "seq", "command", "frame", "lat_deg", "lon_deg", "alt_m", "terrain_m", "clearance_m",
    "elapsed_s", "distance_m", "climbed_m", "descended_m",
]


def check_pair(wpl: Path, csv_path: Path) -> list:
    """Returns the list of problems found for one export pair (empty when they agree)."""
    problems = []
    lines = wpl.read_text().splitlines()
    if not lines or lines[0] != "QGC WPL 110":
        problems.append(f"{wpl}: first line is not 'QGC WPL 110'")
    for n, line in enumerate(lines[1:], start=2):
        if len(line.split("\t")) != 12:
            problems.append(f"{wpl}:{n}: {len(line.split(chr(9)))} tab-separated columns, expected 12")

    loader = mavwp.MAVWPLoader()
    try:
        count = loader.load(str(wpl))
    except Exception as e:  # pymavlink raises MAVWPError or ValueError
        return problems + [f"{wpl}: pymavlink cannot load it: {e}"]

    with csv_path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != CSV_HEADER:
        return problems + [f"{csv_path}: header is {rows[0] if rows else None}, expected {CSV_HEADER}"]
    rows = rows[1:]
    if count != len(rows):
        return problems + [f"{wpl}: pymavlink loaded {count} items, {csv_path} has {len(rows)} rows"]

    for i in range(count):
        w = loader.wp(i)
        row = rows[i]
        where = f"{wpl.name} seq {i}"
        if len(row) != len(CSV_HEADER):
            problems.append(f"{csv_path}: row {i + 2} has {len(row)} fields")
            continue
        seq, command, frame, lat, lon, alt = row[:6]
        if (w.seq, w.command, w.frame) != (int(seq), int(command), int(frame)):
            problems.append(
                f"{where}: WPL (seq, command, frame) = {(w.seq, w.command, w.frame)}, "
                f"CSV {(seq, command, frame)}"
            )
        if lat == "":
            if w.x != 0 or w.y != 0:
                problems.append(f"{where}: CSV has no position, WPL has {w.x}, {w.y}")
            continue
        # Same 8-decimal text in both files: equal to the last bit once parsed; 1e-9° is 0.1 mm.
        if abs(w.x - float(lat)) > 1e-9 or abs(w.y - float(lon)) > 1e-9:
            problems.append(f"{where}: WPL position {w.x}, {w.y}, CSV {lat}, {lon}")
        if not math.isclose(w.z, float(alt), rel_tol=1e-6, abs_tol=1e-4):
            problems.append(f"{where}: WPL altitude {w.z}, CSV {alt}")
        if not (-90 <= w.x <= 90 and -180 <= w.y <= 180):
            problems.append(f"{where}: position {w.x}, {w.y} out of range")
    return problems


def main(argv: list) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    folder = Path(argv[1])
    pairs = []
    for wpl in sorted(folder.glob("*.waypoints")):
        c = wpl.with_suffix(".csv")
        if c.exists():
            pairs.append((wpl, c))
        else:
            print(f"check_wpl: {wpl}: no {c.name} beside it", file=sys.stderr)
    if not pairs:
        print(f"check_wpl: no NAME.waypoints + NAME.csv pair in {folder}", file=sys.stderr)
        print("check_wpl: 0 passed, 1 failed")
        return 1
    passed = failed = 0
    for wpl, c in pairs:
        problems = check_pair(wpl, c)
        if problems:
            failed += 1
            for p in problems:
                print(f"FAIL {p}")
        else:
            passed += 1
            print(f"ok   {wpl.name}: {mavwp.MAVWPLoader().load(str(wpl))} items match {c.name}")
    print(f"check_wpl: {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
