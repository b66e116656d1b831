#!/usr/bin/env python3
"""Independent check of antplan's fence and rally exports.

Usage: python3 tests/python/check_fence.py DIR

DIR holds, per fenced mission NAME, NAME.plan, NAME.fence.txt and (with rally points) NAME.rally.txt
written by antplan, e.g.

    antplan export missions/fenced-30x30.yaml -o DIR/fenced-30x30.plan
    antplan export missions/fenced-30x30.yaml -o DIR/fenced-30x30.waypoints

Checks, with python's json and pymavlink's loaders (the ones MAVProxy's `fence load` and
`rally load` use):

* the .plan is JSON with QGC's geoFence (version 2; polygons with a boolean `inclusion`, a
  `polygon` of >= 3 [lat, lon] pairs and version 1; circles with `inclusion`, `circle.center`
  [lat, lon], a positive `circle.radius` and version 1) and rallyPoints (version 2, points
  [lat, lon, alt]);
* pymavlink.mavwp.MissionItemProtocol_Fence loads NAME.fence.txt, every polygon's vertices are
  consecutive items with param1 equal to their count, and the polygons and circles are those of
  the .plan (same vertices to 1e-7 degrees, same radii);
* pymavlink.mavwp.MissionItemProtocol_Rally loads NAME.rally.txt with the .plan's rally points in
  MAV_FRAME_GLOBAL_RELATIVE_ALT.

Exit status 0 when every mission checks out, 1 otherwise (also when DIR holds no .fence.txt).
"""

import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil, mavwp  # noqa: E402

M = mavutil.mavlink


def close(a, b):
    return abs(a - b) <= 1.5e-7


def check(plan_path: Path, fence_path: Path, rally_path: Path) -> list:
    errs = []
    doc = json.loads(plan_path.read_text())
    gf, rp = doc["geoFence"], doc["rallyPoints"]
    if gf.get("version") != 2 or rp.get("version") != 2:
        errs.append(f"{plan_path}: geoFence/rallyPoints version is not 2")
    for i, p in enumerate(gf["polygons"]):
        if not isinstance(p["inclusion"], bool) or p["version"] != 1 or len(p["polygon"]) < 3:
            errs.append(f"{plan_path}: polygons[{i}] is not a QGC fence polygon")
    for i, c in enumerate(gf["circles"]):
        if not isinstance(c["inclusion"], bool) or c["version"] != 1 or not c["circle"]["radius"] > 0:
            errs.append(f"{plan_path}: circles[{i}] is not a QGC fence circle")
        if len(c["circle"]["center"]) != 2:
            errs.append(f"{plan_path}: circles[{i}].circle.center is not [lat, lon]")

    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(fence_path))
    items = [loader.item(k) for k in range(loader.count())]
    polys, circles, k = [], [], 0
    while k < len(items):
        it = items[k]
        if it.command in (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = int(it.param1)
            group = items[k:k + n]
            if n < 3 or len(group) != n or any(g.command != it.command or int(g.param1) != n for g in group):
                errs.append(f"{fence_path}: item {k}: a polygon of {n} vertices is not {n} consecutive items")
                break
            polys.append((it.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, [(g.x, g.y) for g in group]))
            k += n
            continue
        if it.command in (M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
            circles.append((it.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, (it.x, it.y), it.param1))
        elif it.command != M.MAV_CMD_NAV_FENCE_RETURN_POINT:
            errs.append(f"{fence_path}: item {k}: command {it.command} is not a fence command")
        k += 1
    if len(polys) != len(gf["polygons"]):
        errs.append(f"{fence_path}: {len(polys)} polygons, the .plan has {len(gf['polygons'])}")
    for (inc, verts), p in zip(polys, gf["polygons"]):
        if inc != p["inclusion"] or len(verts) != len(p["polygon"]) or not all(
            close(a[0], b[0]) and close(a[1], b[1]) for a, b in zip(verts, p["polygon"])
        ):
            errs.append(f"{fence_path}: a polygon differs from the .plan's")
    if len(circles) != len(gf["circles"]):
        errs.append(f"{fence_path}: {len(circles)} circles, the .plan has {len(gf['circles'])}")
    for (inc, c, r), q in zip(circles, gf["circles"]):
        qc = q["circle"]
        if inc != q["inclusion"] or not (close(c[0], qc["center"][0]) and close(c[1], qc["center"][1])) or abs(r - qc["radius"]) > 1e-3:
            errs.append(f"{fence_path}: a circle differs from the .plan's")

    if rp["points"]:
        rl = mavwp.MissionItemProtocol_Rally()
        rl.load(str(rally_path))
        got = [rl.item(k) for k in range(rl.count())]
        if len(got) != len(rp["points"]):
            errs.append(f"{rally_path}: {len(got)} rally points, the .plan has {len(rp['points'])}")
        for g, p in zip(got, rp["points"]):
            if g.command != M.MAV_CMD_NAV_RALLY_POINT or g.frame != M.MAV_FRAME_GLOBAL_RELATIVE_ALT:
                errs.append(f"{rally_path}: item {g.seq} is not a relative-altitude rally point")
            if not (close(g.x, p[0]) and close(g.y, p[1]) and abs(g.z - p[2]) < 1e-3):
                errs.append(f"{rally_path}: item {g.seq} differs from the .plan's point")
    return errs


def main() -> int:
    d = Path(sys.argv[1])
    fences = sorted(d.glob("*.fence.txt"))
    if not fences:
        print(f"{d}: no .fence.txt files", file=sys.stderr)
        return 1
    errs = []
    for f in fences:
        name = f.name[: -len(".fence.txt")]
        errs += check(d / f"{name}.plan", f, d / f"{name}.rally.txt")
        print(f"checked {name}: .plan geoFence/rallyPoints and MAVProxy fence/rally files agree")
    for e in errs:
        print(e, file=sys.stderr)
    return 1 if errs else 0


if __name__ == "__main__":
    sys.exit(main())
