#!/usr/bin/env python3
"""A ground station written with pymavlink that uploads a mission to antplan's simulated vehicle,
reads it back, compares it item by item, clears it and checks that only home remains.

It drives the GCS side of the mission protocol with its own code (MISSION_COUNT resent every
1.5 s until the first request, every MISSION_REQUEST_INT / MISSION_REQUEST answered, then
MISSION_REQUEST_LIST and one MISSION_REQUEST_INT per item with retries), so that antplan's sim is
checked against an independent implementation. Exit status 0 when everything matches, 1 otherwise.

Usage: MAVLINK20=1 python3 gcs_pymavlink.py --to udpout:127.0.0.1:PORT [--items 50] [--timeout 30]
"""

import argparse
import math
import os
import sys
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set first)

MISSION = 0


class Failure(Exception):
    pass


def make_items(n):
    """Home, a take-off, waypoints, a landing: (frame, command, params, x, y, z)."""
    items = [(0, 16, [0, 0, 0, 0], 463000000, 82500000, 812.5)]
    items.append((3, 22, [0, 0, 0, math.nan], 463000100, 82500100, 40.0))
    for i in range(2, n - 1):
        items.append((3, 16, [i % 3, 2.0, 0, 0], 463000000 + 1234 * i, 82500000 - 2345 * i, 50.0 + i * 0.25))
    items.append((3, 21, [0, 0, 0, math.nan], 463000000 + 1234 * n, 82500000, 0.0))
    return items


def recv(m, types, deadline):
    while time.time() < deadline:
        msg = m.recv_match(type=types, blocking=True, timeout=0.05)
        if msg is not None and getattr(msg, "mission_type", MISSION) == MISSION:
            return msg
    return None


def upload(m, ts, tc, items, give_up):
    mav = m.mav
    mav.mission_count_send(ts, tc, len(items), MISSION)
    first = True
    last_count = time.time()
    sent = set()
    last_heard = time.time()
    while time.time() < give_up:
        msg = recv(m, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], time.time() + 0.1)
        if msg is None:
            if first and time.time() - last_count > 1.5:
                mav.mission_count_send(ts, tc, len(items), MISSION)
                last_count = time.time()
            if len(sent) == len(items) and time.time() - last_heard > 2.0:
                # Every item went out and the vehicle went quiet: the final ACK was lost.
                # The readback will tell.
                return
            continue
        last_heard = time.time()
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavutil.mavlink.MAV_MISSION_ACCEPTED:
                return
            if msg.type == mavutil.mavlink.MAV_MISSION_INVALID_SEQUENCE:
                continue
            raise Failure(f"upload rejected: MISSION_ACK type {msg.type}")
        first = False
        if msg.seq >= len(items):
            raise Failure(f"vehicle requested seq {msg.seq} of {len(items)}")
        sent.add(msg.seq)
        frame, cmd, p, x, y, z = items[msg.seq]
        mav.mission_item_int_send(ts, tc, msg.seq, frame, cmd, int(msg.seq == 0), 1, *p, x, y, z, MISSION)
    raise Failure("upload: no MISSION_ACK before the timeout")


def download(m, ts, tc, give_up):
    mav = m.mav
    count = None
    while count is None and time.time() < give_up:
        mav.mission_request_list_send(ts, tc, MISSION)
        msg = recv(m, ["MISSION_COUNT"], time.time() + 1.5)
        if msg is not None:
            count = msg.count
    if count is None:
        raise Failure("download: no MISSION_COUNT")
    got = []
    while len(got) < count and time.time() < give_up:
        seq = len(got)
        mav.mission_request_int_send(ts, tc, seq, MISSION)
        msg = recv(m, ["MISSION_ITEM_INT"], time.time() + 0.25)
        if msg is not None and msg.seq == seq:
            got.append(msg)
    if len(got) < count:
        raise Failure(f"download: only {len(got)} of {count} items")
    mav.mission_ack_send(ts, tc, mavutil.mavlink.MAV_MISSION_ACCEPTED, MISSION)
    return got


def same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == b


def compare(items, got):
    if len(items) != len(got):
        raise Failure(f"read back {len(got)} items, uploaded {len(items)}")
    for seq, ((frame, cmd, p, x, y, z), g) in enumerate(zip(items, got)):
        if g.command != cmd or g.frame != frame:
            raise Failure(f"item {seq}: command/frame {g.command}/{g.frame}, uploaded {cmd}/{frame}")
        if abs(g.x - x) > 1 or abs(g.y - y) > 1 or abs(g.z - z) > 0.01:
            raise Failure(f"item {seq}: position {g.x},{g.y},{g.z}, uploaded {x},{y},{z}")
        for k, (a, b) in enumerate(zip(p, [g.param1, g.param2, g.param3, g.param4])):
            if not same(float(a), b):
                raise Failure(f"item {seq}: param {k + 1} {b}, uploaded {a}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--to", required=True, help="pymavlink connection string, e.g. udpout:127.0.0.1:14560")
    ap.add_argument("--items", type=int, default=50)
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()
    give_up = time.time() + args.timeout

    m = mavutil.mavlink_connection(args.to, source_system=255, source_component=190, dialect="ardupilotmega")
    hb = None
    while hb is None and time.time() < give_up:
        m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
    if hb is None:
        print("no heartbeat from the vehicle", file=sys.stderr)
        return 1
    ts, tc = hb.get_srcSystem(), hb.get_srcComponent()
    if hb.autopilot != mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA or hb.type != mavutil.mavlink.MAV_TYPE_QUADROTOR:
        print(f"unexpected heartbeat: autopilot {hb.autopilot} type {hb.type}", file=sys.stderr)
        return 1
    items = make_items(args.items)
    try:
        upload(m, ts, tc, items, give_up)
        compare(items, download(m, ts, tc, give_up))
        m.mav.mission_clear_all_send(ts, tc, MISSION)
        ack = recv(m, ["MISSION_ACK"], time.time() + 3.0)
        if ack is None or ack.type != mavutil.mavlink.MAV_MISSION_ACCEPTED:
            raise Failure("clear: no MISSION_ACK ACCEPTED")
        left = download(m, ts, tc, give_up)
        if len(left) != 1:
            raise Failure(f"after a clear the vehicle holds {len(left)} items, expected home only")
    except Failure as e:
        print(f"FAILED: {e}", file=sys.stderr)
        return 1
    print(f"OK: {len(items)} items uploaded, read back identical, cleared to home")
    return 0


if __name__ == "__main__":
    sys.exit(main())
