"""What the peer benchmarks share (peer_mavproxy.py, peer_mavsdk.py): endpoints, the QGC WPL 110
reader, the item comparison and the one JSON line they print."""

import json
import math
import signal

# MAV_FRAME_*_INT aliases read as their plain frame (same meaning, deprecated ids).
FRAME_ALIASES = {5: 0, 6: 3, 11: 10}
LATLON_TOL = 1e-7 + 1e-9   # one unit of MISSION_ITEM_INT's 1e-7 deg, plus float slack
ALT_TOL = 0.01 + 1e-6
PARAM_TOL = 1e-4


class UsageError(Exception):
    """Bad arguments or input file: exit status 2."""


def parse_endpoint(text):
    """Return (kind, host, port) for udpout:/udpin:/tcp:/tcpout:HOST:PORT."""
    kind, sep, rest = text.partition(":")
    host, sep2, port = rest.rpartition(":")
    kind = {"tcpout": "tcp"}.get(kind, kind)
    if not sep or not sep2 or kind not in ("udpout", "udpin", "tcp") or not host:
        raise UsageError("endpoint must be udpout:HOST:PORT, udpin:HOST:PORT or tcp:HOST:PORT, got %r" % text)
    try:
        port_num = int(port)
    except ValueError:
        raise UsageError("bad port in endpoint %r" % text) from None
    if not 0 < port_num < 65536:
        raise UsageError("bad port in endpoint %r" % text)
    return kind, host, port_num


def read_waypoints(path):
    """Read a QGC WPL 110 file into a list of dicts, in file order."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise UsageError("cannot read %s: %s" % (path, e)) from None
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise UsageError("%s: first line is not 'QGC WPL 110'" % path)
    items = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cols = line.split("\t") if "\t" in line else line.split()
        if len(cols) != 12:
            raise UsageError("%s:%d: %d columns, expected 12" % (path, n, len(cols)))
        try:
            items.append({
                "seq": int(cols[0]), "current": int(cols[1]), "frame": int(cols[2]),
                "command": int(cols[3]), "params": [float(c) for c in cols[4:8]],
                "x": float(cols[8]), "y": float(cols[9]), "z": float(cols[10]),
                "autocontinue": int(float(cols[11])),
            })
        except ValueError as e:
            raise UsageError("%s:%d: %s" % (path, n, e)) from None
    if len(items) < 2:
        raise UsageError("%s: needs the home row and at least one mission item" % path)
    for i, item in enumerate(items):
        if item["seq"] != i:
            raise UsageError("%s: row %d has seq %d" % (path, i, item["seq"]))
    return items


def _close(a, b, tol):
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol


def compare_items(expected, got):
    """Return (differences, coordinates read back one 1e-7 deg unit off); row 0 is skipped.

    No differences means matched. A coordinate one unit off is within the tolerance; it is
    counted because it shows a sender that truncates degrees * 1e7 instead of rounding.
    """
    diffs = []
    one_unit_off = 0
    if len(got) != len(expected):
        diffs.append("read back %d items, expected %d" % (len(got), len(expected)))
    for want, have in zip(expected[1:], got[1:]):
        seq = want["seq"]
        if have["command"] != want["command"]:
            diffs.append("seq %d: command %d != %d" % (seq, have["command"], want["command"]))
            continue
        if FRAME_ALIASES.get(have["frame"], have["frame"]) != FRAME_ALIASES.get(want["frame"], want["frame"]):
            diffs.append("seq %d: frame %d != %d" % (seq, have["frame"], want["frame"]))
        for name, tol in (("x", LATLON_TOL), ("y", LATLON_TOL), ("z", ALT_TOL)):
            if name != "z" and _close(have[name], want[name], tol):
                one_unit_off += abs(have[name] - want[name]) > 0.5e-7
            if not _close(have[name], want[name], tol):
                label, places = {"x": ("lat", 7), "y": ("lon", 7), "z": ("alt", 3)}[name]
                diffs.append("seq %d: %s %.*f != %.*f" % (seq, label, places, have[name], places, want[name]))
        for k in range(4):
            if not _close(have["params"][k], want["params"][k], PARAM_TOL):
                diffs.append("seq %d: param%d %g != %g" % (seq, k + 1, have["params"][k], want["params"][k]))
    return diffs, one_unit_off


def emit(tool, version, items, upload_s, readback_s, matched, detail):
    total = None if upload_s is None or readback_s is None else round(upload_s + readback_s, 6)
    print(json.dumps({
        "tool": tool, "version": version, "items": items,
        "upload_s": None if upload_s is None else round(upload_s, 6),
        "readback_s": None if readback_s is None else round(readback_s, 6),
        "total_s": total, "matched": matched, "detail": detail,
    }), flush=True)


def parse_arguments(description, after_heartbeat, log, argv=None):
    """The command line both peers take: --endpoint, --waypoints, --timeout, --settle, --expect,
    --verbose (`after_heartbeat` says when --settle starts, `log` what --verbose copies)."""
    import argparse

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--endpoint", required=True,
                        help="udpout:HOST:PORT, udpin:HOST:PORT or tcp:HOST:PORT (tcpout: also accepted)")
    parser.add_argument("--waypoints", required=True, help="QGC WPL 110 file to upload (row 0 = home)")
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds allowed from connect to the end of the readback (default 300)")
    parser.add_argument("--settle", type=float, default=1.0,
                        help="seconds to wait %s before uploading (default 1)" % after_heartbeat)
    parser.add_argument("--expect", metavar="FILE",
                        help="compare the readback with this QGC WPL file instead of --waypoints")
    parser.add_argument("--verbose", action="store_true", help="copy %s to stderr" % log)
    args = parser.parse_args(argv)
    if args.timeout <= 0 or args.settle < 0:
        parser.error("--timeout must be > 0 and --settle >= 0")
    return args


def _exit_on_signal(signum, _frame):
    raise SystemExit(128 + signum)


def main(run, version, emit_line, description, after_heartbeat, log, argv=None):
    """A peer's whole command: parses its arguments (`parse_arguments`), makes SIGTERM and
    SIGHUP unwind like Ctrl-C (so that the tool under test is stopped on the way out), and runs
    `run(args)`; a UsageError is one JSON line (`emit_line` with `version()`) and status 2."""
    args = parse_arguments(description, after_heartbeat, log, argv)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _exit_on_signal)
    try:
        return run(args)
    except UsageError as e:
        emit_line(version(), 0, None, None, False, str(e))
        return 2
