#!/usr/bin/env python3
"""Time MAVSDK's own mission upload and readback against an autopilot.

Peer benchmark for antplan: how long does MAVSDK (pip package ``mavsdk``, 4.x)
take to upload a QGC WPL 110 mission over MAVLink and read it back, and does
what it reads back equal what was sent?

How it measures
---------------
``mavsdk`` 4.x is MAVSDK's native binding: the C++ library (libcmavsdk.so,
bundled in the wheel) is called in-process through ctypes; there is no
mavsdk_server and no gRPC any more (that API lives on as ``mavsdk-grpc``). The
script opens one MAVSDK connection as a ground station, waits for the first
autopilot, then ``--settle`` seconds for the connection's start-up traffic to
pass, and uses the MissionRaw plugin:

* upload: ``mission_raw.upload_mission(items)`` with every row of the file,
  home (seq 0) included, as MISSION_ITEM_INT (lat/lon rounded to 1e-7 deg);
* readback: ``mission_raw.download_mission()`` (MAVSDK 4.1 has one
  MISSION_REQUEST_INT in flight at a time, and ends with a MISSION_ACK).

Both are called through their ``*_async`` variants so that every wait is
bounded by ``--timeout`` (a transfer still running then is cancelled).
upload_s runs from the call (MAVSDK then sends MISSION_COUNT) to MAVSDK's
result callback, which it gives after the MISSION_ACK (ACCEPTED); readback_s
from the download call (MAVSDK sends MISSION_REQUEST_LIST) to its callback with
the whole list; total_s is their sum. The calls convert 100 items between
Python and C, a fraction of a millisecond. MAVSDK's own log goes to stderr
with ``--verbose`` and is dropped otherwise (it would print on stdout); set
MAVSDK_MISSION_TRANSFER_DEBUGGING=1 as well to see each transfer message.

matched: every item MAVSDK read back equals the file's (command, frame,
lat/lon within 1e-7 deg, i.e. one unit of MISSION_ITEM_INT, alt within 0.01 m,
param1-4 within 1e-4), skipping row 0, the home item, which ArduPilot rewrites.

Output: one JSON line on stdout: tool, version, items (as MAVSDK sent them,
home included), upload_s, readback_s, total_s, matched, detail. Exit status 0
when matched, 1 otherwise (rejected, mismatch, timeout, no vehicle), 2 on a
usage error or when MAVSDK is missing or unusable.

    python3 peer_mavsdk.py --endpoint tcp:127.0.0.1:5812 --waypoints m.waypoints
"""

import sys
import threading
import time

TOOL = "mavsdk"

# Frames whose x/y are degrees (MISSION_ITEM_INT carries them * 1e7); others are sent as they are.
GLOBAL_FRAMES = {0, 3, 10, 5, 6, 11}

import peer_common  # noqa: E402  (beside this file)
from peer_common import (  # noqa: E402
    compare_items, parse_endpoint, read_waypoints,
)


def emit(version, items, upload_s, readback_s, matched, detail):
    peer_common.emit(TOOL, version, items, upload_s, readback_s, matched, detail)


# ------------------------------------------------------------- MAVSDK part
def mavsdk_urls(kind, host, port):
    """MAVSDK's connection URL for an endpoint."""
    scheme = {"udpout": "udpout", "udpin": "udpin", "tcp": "tcpout"}[kind]
    return "%s://%s:%d" % (scheme, host, port)


def to_mavsdk_item(item, item_class):
    """A file row as MAVSDK's MissionItem (MISSION_ITEM_INT: degrees * 1e7, rounded)."""
    scale = 1e7 if item["frame"] in GLOBAL_FRAMES else 1.0
    p = item["params"]
    return item_class(seq=item["seq"], frame=item["frame"], command=item["command"],
                       current=item["current"], autocontinue=item["autocontinue"],
                       param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=int(round(item["x"] * scale)), y=int(round(item["y"] * scale)),
                       z=item["z"], mission_type=0)


def from_mavsdk_item(m):
    """A MissionItem read back, in the file's units."""
    scale = 1e-7 if m.frame in GLOBAL_FRAMES else 1.0
    return {"seq": m.seq, "frame": m.frame, "command": m.command, "current": m.current,
            "autocontinue": m.autocontinue, "params": [m.param1, m.param2, m.param3, m.param4],
            "x": m.x * scale, "y": m.y * scale, "z": m.z}


class Pending:
    """A MAVSDK async call's result, with the time its callback ran."""

    def __init__(self):
        self.done = threading.Event()
        self.result = None
        self.data = None
        self.at = None

    def callback(self, result, *rest):
        # upload: (result, user_data); download: (result, items, user_data);
        # first autopilot: (system or None,)
        self.at = time.monotonic()
        self.result = result
        self.data = rest[0] if len(rest) > 1 else None
        self.done.set()


def mavsdk_version():
    try:
        from importlib.metadata import PackageNotFoundError, version
        return version("mavsdk")
    except PackageNotFoundError:
        return None


def run(args):
    kind, host, port = parse_endpoint(args.endpoint)
    expected = read_waypoints(args.waypoints)
    compare_to = read_waypoints(args.expect) if args.expect else expected
    version = mavsdk_version()
    try:
        import mavsdk
        from mavsdk.plugins.mission_raw import MissionItem, MissionRaw, MissionRawResult
    except ImportError as e:
        emit(version, 0, None, None, False,
             "needs mavsdk >= 4 (the native binding; pip install mavsdk): %s" % e)
        return 2

    log = []   # MAVSDK's last warnings and errors, for the detail of a failure

    def on_log(level, message, _file, _line):
        if level >= mavsdk.LogLevel.WARN:
            log.append(message)
            del log[:-3]
        if args.verbose:
            print("mavsdk: %s %s" % (level.name, message), file=sys.stderr, flush=True)
        return True  # keep MAVSDK's own printing off stdout

    def fail(n, upload_s, readback_s, why):
        emit(version, n, upload_s, readback_s, False,
             why + ("; MAVSDK said: " + " | ".join(log) if log else ""))
        return 1

    mavsdk.log_subscribe(on_log)
    deadline = time.monotonic() + args.timeout
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
        mavsdk.ComponentType.GROUND_STATION))
    try:
        version = "%s (MAVSDK %s)" % (version, sdk.version())
        url = mavsdk_urls(kind, host, port)
        res = sdk.add_any_connection(url)
        if res != mavsdk.ConnectionResult.SUCCESS:
            return fail(0, None, None, "connection %s failed: %s" % (url, res.name))
        found = Pending()   # the async wait keeps the main thread free for signals
        wait = sdk.first_autopilot_async(max(0.1, deadline - time.monotonic()), found.callback)
        found.done.wait(max(0.0, deadline - time.monotonic()) + 1.0)
        sdk.cancel_first_autopilot(wait)
        system = found.result
        if system is None:
            return fail(0, None, None, "no autopilot on %s within the timeout" % url)
        time.sleep(min(args.settle, max(0.0, deadline - time.monotonic())))
        mission = MissionRaw(system)
        items = [to_mavsdk_item(it, MissionItem) for it in expected]
        n = len(items)

        up = Pending()
        t_up = time.monotonic()
        mission.upload_mission_async(items, up.callback)
        if not up.done.wait(max(0.0, deadline - time.monotonic())):
            mission.cancel_mission_upload()
            return fail(n, None, None, "upload timed out")
        upload_s = up.at - t_up
        if up.result != MissionRawResult.SUCCESS:
            return fail(n, upload_s, None, "upload failed: %s" % up.result.name)

        down = Pending()
        t_down = time.monotonic()
        mission.download_mission_async(down.callback)
        if not down.done.wait(max(0.0, deadline - time.monotonic())):
            mission.cancel_mission_download()
            return fail(n, upload_s, None, "readback timed out")
        readback_s = down.at - t_down
        if down.result != MissionRawResult.SUCCESS:
            return fail(n, upload_s, readback_s, "readback failed: %s" % down.result.name)
    finally:
        sdk.destroy()
        mavsdk.log_unsubscribe()

    got = [from_mavsdk_item(m) for m in down.data or []]
    diffs, one_unit_off = compare_items(compare_to, got)
    detail = "upload: %d items; readback: %d items; %d lat/lon values read back 1e-7 deg off" % (
        n, len(got), one_unit_off)
    if diffs:
        detail = "%d differences: %s; %s" % (len(diffs), "; ".join(diffs[:5]), detail)
    emit(version, n, upload_s, readback_s, not diffs, detail)
    return 0 if not diffs else 1


def main(argv=None):
    return peer_common.main(
        run, mavsdk_version, emit,
        "Time MAVSDK's mission upload (mission_raw.upload_mission) and readback "
        "(mission_raw.download_mission) and check that the readback equals the file; "
        "prints one JSON line.",
        "after the autopilot is found", "MAVSDK's log", argv)


if __name__ == "__main__":
    sys.exit(main())
