#!/usr/bin/env python3
"""A minimal MAVLink 2 vehicle written with pymavlink, for antplan's interoperability tests.

It listens on udpin:127.0.0.1:PORT (0 = a free port; the first stdout line says which), heartbeats
as an ArduPilot quadrotor once a ground station has spoken, and serves the vehicle side of the
mission protocol independently of antplan's code: on MISSION_COUNT it requests every item itself
(MISSION_REQUEST_INT for even seqs, the legacy MISSION_REQUEST for odd ones, as ArduPilot still
does), re-requests after 250 ms, acknowledges with MISSION_ACK; it answers MISSION_REQUEST_LIST and
MISSION_REQUEST(_INT) for downloads, and MISSION_CLEAR_ALL. After each completed upload it writes
the stored mission to --out as JSON (seq, frame, command, params, x, y, z).

With --no-final-ack it stores a completed upload but never sends its MISSION_ACK (a vehicle whose
ACK was lost on the link); --log FILE appends one line per MISSION_COUNT heard, `COUNT type=T count=N`,
of any mission type (it serves only the mission type itself).

Usage: MAVLINK20=1 python3 vehicle_pymavlink.py --out mission.json [--port 0] [--duration 60]
       [--no-final-ack] [--log counts.txt]
"""

import argparse
import json
import os
import sys
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set first)

MISSION = 0  # MAV_MISSION_TYPE_MISSION


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--out", required=True, help="where to write the stored mission (JSON)")
    ap.add_argument("--duration", type=float, default=60.0, help="exit after this many seconds")
    ap.add_argument("--sysid", type=int, default=1)
    ap.add_argument("--no-final-ack", action="store_true", help="never acknowledge a completed upload")
    ap.add_argument("--log", help="append a line per MISSION_COUNT heard to this file")
    args = ap.parse_args()

    m = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{args.port}",
        source_system=args.sysid,
        source_component=1,
        dialect="ardupilotmega",
    )
    port = m.port.getsockname()[1]
    print(f"listening udpin:127.0.0.1:{port}", flush=True)
    mav = m.mav
    mission = []  # stored items, dicts
    receiving = None  # (sysid, compid, count, items, last_request_time, attempts)
    next_hb = 0.0
    heard = False
    end = time.time() + args.duration

    def request(to_sys, to_comp, seq):
        if seq % 2 == 0:
            mav.mission_request_int_send(to_sys, to_comp, seq, MISSION)
        else:
            mav.mission_request_send(to_sys, to_comp, seq, MISSION)

    while time.time() < end:
        now = time.time()
        if heard and now >= next_hb:
            mav.heartbeat_send(
                mavutil.mavlink.MAV_TYPE_QUADROTOR,
                mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                0,
                mavutil.mavlink.MAV_STATE_STANDBY,
            )
            next_hb = now + 1.0
        if receiving is not None and now - receiving[4] > 0.25:
            sysid, compid, count, items, _, attempts = receiving
            if attempts >= 20:
                mav.mission_ack_send(
                    sysid, compid, mavutil.mavlink.MAV_MISSION_OPERATION_CANCELLED, MISSION
                )
                receiving = None
            else:
                request(sysid, compid, len(items))
                receiving = (sysid, compid, count, items, now, attempts + 1)

        msg = m.recv_match(blocking=True, timeout=0.02)
        if msg is None:
            continue
        t = msg.get_type()
        src_sys, src_comp = msg.get_srcSystem(), msg.get_srcComponent()
        if t == "HEARTBEAT":
            if not heard:
                heard = True
                next_hb = 0.0
            continue
        if t == "MISSION_COUNT" and args.log:
            with open(args.log, "a") as f:
                f.write(f"COUNT type={getattr(msg, 'mission_type', MISSION)} count={msg.count}\n")
        if getattr(msg, "mission_type", MISSION) != MISSION:
            continue
        if getattr(msg, "target_system", args.sysid) not in (0, args.sysid):
            continue
        if t == "MISSION_COUNT":
            if msg.count == 0:
                mission = mission[:1]
                mav.mission_ack_send(src_sys, src_comp, mavutil.mavlink.MAV_MISSION_ACCEPTED, MISSION)
            else:
                receiving = (src_sys, src_comp, msg.count, [], time.time(), 0)
                request(src_sys, src_comp, 0)
        elif t == "MISSION_ITEM_INT" and receiving is not None:
            sysid, compid, count, items, _, _ = receiving
            if msg.seq != len(items):
                mav.mission_ack_send(
                    src_sys, src_comp, mavutil.mavlink.MAV_MISSION_INVALID_SEQUENCE, MISSION
                )
                continue
            items.append(
                {
                    "seq": msg.seq,
                    "frame": msg.frame,
                    "command": msg.command,
                    "current": msg.current,
                    "autocontinue": msg.autocontinue,
                    "params": [msg.param1, msg.param2, msg.param3, msg.param4],
                    "x": msg.x,
                    "y": msg.y,
                    "z": msg.z,
                }
            )
            if len(items) == count:
                mission = items
                receiving = None
                with open(args.out, "w") as f:
                    # NaN params are written as null.
                    json.dump(
                        [
                            {**i, "params": [None if p != p else p for p in i["params"]]}
                            for i in mission
                        ],
                        f,
                    )
                if not args.no_final_ack:
                    mav.mission_ack_send(
                        src_sys, src_comp, mavutil.mavlink.MAV_MISSION_ACCEPTED, MISSION
                    )
            else:
                receiving = (sysid, compid, count, items, time.time(), 0)
                request(sysid, compid, len(items))
        elif t == "MISSION_REQUEST_LIST":
            mav.mission_count_send(src_sys, src_comp, len(mission), MISSION)
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if msg.seq >= len(mission):
                mav.mission_ack_send(
                    src_sys, src_comp, mavutil.mavlink.MAV_MISSION_INVALID_SEQUENCE, MISSION
                )
                continue
            i = mission[msg.seq]
            mav.mission_item_int_send(
                src_sys, src_comp, i["seq"], i["frame"], i["command"], i["current"],
                i["autocontinue"], *i["params"], i["x"], i["y"], i["z"], MISSION,
            )
        elif t == "MISSION_CLEAR_ALL":
            mission = mission[:1]
            mav.mission_ack_send(src_sys, src_comp, mavutil.mavlink.MAV_MISSION_ACCEPTED, MISSION)
    return 0


if __name__ == "__main__":
    sys.exit(main())
