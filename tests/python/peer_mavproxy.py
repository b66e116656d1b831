#!/usr/bin/env python3
"""Time MAVProxy's own mission upload and readback against an autopilot.

Peer benchmark for antplan: how long does MAVProxy (pip package ``MAVProxy``,
1.8.x) take to upload a QGC WPL 110 mission over MAVLink and read it back, and
does what it reads back equal what was sent?

How it measures
---------------
The script starts MAVProxy as a subprocess::

    python3 -m MAVProxy.mavproxy --master ENDPOINT --non-interactive --no-state \
        --default-modules wp --cmd "module load peer_mavproxy"

with this file's folder on PYTHONPATH, so that MAVProxy loads this same file as
one of its plugin modules (MAVProxy's own extension mechanism; the ``init()``
below is the entry point). Only MAVProxy's ``wp`` module is loaded besides its
link module, so no parameter download or other module competes for the link;
HOME points at an empty temporary folder so that no ``~/.mavinit.scr`` changes
MAVProxy's behaviour. Inside MAVProxy the plugin

1. waits for the autopilot's HEARTBEAT (out of MAV_STATE_BOOT), then ``--settle``
   seconds for the connection's start-up traffic to pass;
2. queues the user command ``wp load FILE`` on MAVProxy's command queue, exactly
   as if typed at the ``MAV>`` prompt: MAVProxy's mavwp loader reads the file
   and its wp module sends MISSION_COUNT and answers the autopilot's
   MISSION_REQUEST(_INT)s;
3. on the MISSION_ACK, queues ``wp list``: the wp module sends
   MISSION_REQUEST_LIST and requests the items (MAVProxy keeps up to 5
   MISSION_REQUEST_INTs in flight, re-requesting after 2 s);
4. when the wp module holds the whole list, reports the items it holds and the
   timings on one marker line of MAVProxy's stdout, and stops MAVProxy.

Times come from inside MAVProxy's process (time.monotonic): a hook on the
link's send callback stamps every mission message MAVProxy sends, the module
packet hook every one it receives. upload_s runs from the MISSION_COUNT sent to
the MISSION_ACK (ACCEPTED) received; readback_s from the MISSION_REQUEST_LIST
sent to the moment the wp module holds the last item (after its own handling
of it, which for ``wp list`` includes printing the list); total_s is their sum.
The hooks only observe; they change nothing MAVProxy sends.

matched: every item the wp module read back equals the file's (command, frame,
lat/lon within 1e-7 deg, i.e. one unit of MISSION_ITEM_INT, alt within 0.01 m,
param1-4 within 1e-4), skipping row 0, the home item, which ArduPilot rewrites.

Output: one JSON line on stdout: tool, version, items (as MAVProxy sent them,
home included), upload_s, readback_s, total_s, matched, detail. Exit status 0
when matched, 1 otherwise (rejected, mismatch, timeout, no vehicle), 2 on a
usage error or when MAVProxy is missing or fails.

    python3 peer_mavproxy.py --endpoint tcp:127.0.0.1:5812 --waypoints m.waypoints
"""

import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time

TOOL = "mavproxy"
PLUGIN = os.path.splitext(os.path.basename(os.path.abspath(__file__)))[0]
RESULT_MARKER = "PEER_MAVPROXY_RESULT "
CONFIG_ENV = "PEER_MAVPROXY_CONFIG"

import peer_common  # noqa: E402  (beside this file)
from peer_common import (  # noqa: E402
    UsageError, compare_items, parse_endpoint, read_waypoints,
)


def emit(version, items, upload_s, readback_s, matched, detail):
    peer_common.emit(TOOL, version, items, upload_s, readback_s, matched, detail)


# ------------------------------------------------------ the MAVProxy plugin
def init(mpstate):
    """MAVProxy module entry point (``module load peer_mavproxy``)."""
    return _plugin_class()(mpstate)


def _plugin_class():
    from MAVProxy.modules.lib import mp_module
    from pymavlink import mavutil

    mavlink = mavutil.mavlink

    class PeerBenchModule(mp_module.MPModule):
        """Drives `wp load` then `wp list` and stamps the mission traffic."""

        def __init__(self, mpstate):
            super().__init__(mpstate, PLUGIN, "antplan peer benchmark")
            cfg = json.loads(os.environ.get(CONFIG_ENV, "{}"))
            self.path = cfg.get("waypoints", "")
            self.settle = float(cfg.get("settle", 1.0))
            # The driver's deadline (wall clock, the only clock shared by the two processes).
            self.deadline = time.monotonic() + float(cfg.get("deadline_unix", time.time() + 300)) - time.time()
            self.driver_pid = cfg.get("driver_pid")
            self.state = "connect"
            self.ready_at = None
            self.hooked = None
            self.count_sent = None
            self.t = {}                    # phase stamps, time.monotonic()
            self.up_requests = 0           # MISSION_REQUEST(_INT) from the vehicle
            self.up_items_sent = 0
            self.rb_requests = []          # seqs MAVProxy requested during readback
            self.rb_received = []          # seqs received during readback
            self.rb_outstanding = set()
            self.rb_max_in_flight = 0
            self.finished = False

        # -- hooks
        def _on_send(self, m, *args, **kwargs):
            try:
                self._record_sent(m)
            except Exception as e:  # never break MAVProxy's send path
                self._finish(False, "send hook failed: %r" % e)
            if self.hooked[0] is not None:
                self.hooked[0](m, *args, **kwargs)

        def _record_sent(self, m):
            mtype = m.get_type()
            if not mtype.startswith("MISSION") or getattr(m, "mission_type", 0) != 0:
                return
            now = time.monotonic()
            if self.state == "upload":
                if mtype == "MISSION_COUNT" and "upload_start" not in self.t:
                    self.t["upload_start"] = now
                    self.count_sent = m.count
                elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM"):
                    self.up_items_sent += 1
            elif self.state == "readback":
                if mtype == "MISSION_REQUEST_LIST" and "readback_start" not in self.t:
                    self.t["readback_start"] = now
                elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    self.rb_requests.append(m.seq)
                    self.rb_outstanding.add(m.seq)
                    # In flight: requested and not yet held by the wp module. Its state is used
                    # because it sends the next request before this module sees the item that
                    # prompted it.
                    wp = self.module("wp")
                    held = wp.wploader.count()
                    self.rb_outstanding = {s for s in self.rb_outstanding
                                           if s >= held and s not in wp.wp_received}
                    self.rb_max_in_flight = max(self.rb_max_in_flight, len(self.rb_outstanding))

        def _install_send_hook(self):
            mav = self.master.mav
            self.hooked = (mav.send_callback, mav.send_callback_args, mav.send_callback_kwargs)
            mav.set_send_callback(self._on_send, *(mav.send_callback_args or ()),
                                  **(mav.send_callback_kwargs or {}))

        def mavlink_packet(self, m):
            try:
                self._on_packet(m)
            except Exception as e:
                self._finish(False, "packet hook failed: %r" % e)

        def _on_packet(self, m):
            mtype = m.get_type()
            if mtype == "HEARTBEAT":
                if (m.type != mavlink.MAV_TYPE_GCS and m.autopilot != mavlink.MAV_AUTOPILOT_INVALID
                        and m.system_status != mavlink.MAV_STATE_BOOT and self.ready_at is None):
                    self.ready_at = time.monotonic()
                return
            if not mtype.startswith("MISSION") or getattr(m, "mission_type", 0) != 0:
                return
            now = time.monotonic()
            if self.state == "upload":
                if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    self.up_requests += 1
                elif mtype == "MISSION_ACK" and "upload_start" in self.t:
                    if m.type != mavlink.MAV_MISSION_ACCEPTED:
                        name = mavlink.enums["MAV_MISSION_RESULT"].get(m.type)
                        self._finish(False, "upload rejected: MISSION_ACK %s" % (name.name if name else m.type))
                        return
                    self.t["upload_end"] = now
                    self.state = "readback"
                    self.mpstate.input_queue.put("wp list")
            elif self.state == "readback" and "readback_start" in self.t:
                if mtype == "MISSION_COUNT":
                    self.t.setdefault("count_received", now)
                elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM"):
                    self.rb_received.append(m.seq)
                    self.rb_outstanding.discard(m.seq)
                    wp = self.module("wp")
                    loader = wp.wploader
                    if (wp.wp_op is None and "count_received" in self.t
                            and loader.count() == loader.expected_count):
                        self.t["readback_end"] = now
                        self._finish(True, "")

        def idle_task(self):
            try:
                self._step()
            except Exception as e:
                self._finish(False, "idle task failed: %r" % e)

        def _step(self):
            if self.finished:
                return
            now = time.monotonic()
            if self.driver_pid is not None and os.getppid() != self.driver_pid:
                self._finish(False, "the driver script is gone")
                return
            if now > self.deadline:
                self._finish(False, "timeout in phase %s" % self.state)
                return
            if self.state == "connect":
                master = self.master
                if master is None or self.ready_at is None or self.target_system == 0:
                    return
                if now < self.ready_at + self.settle:
                    return
                if self.module("wp") is None or not master.mavlink20():
                    self._finish(False, "MAVProxy's wp module is not loaded or not on MAVLink 2")
                    return
                self._install_send_hook()
                self.state = "upload"
                self.t["upload_queued"] = now
                self.mpstate.input_queue.put('wp load "%s"' % self.path)
            elif self.state == "upload" and "upload_start" not in self.t:
                if now > self.t["upload_queued"] + 10:
                    self._finish(False, "MAVProxy sent no MISSION_COUNT after 'wp load' (file refused?)")

        def _finish(self, ok, error):
            if self.finished:
                return
            self.finished = True
            items = []
            wp = self.module("wp")
            if ok and wp is not None:
                for w in wp.wploader.wpoints:
                    items.append({
                        "seq": w.seq, "frame": w.frame, "command": w.command,
                        "current": w.current, "autocontinue": w.autocontinue,
                        "params": [w.param1, w.param2, w.param3, w.param4],
                        "x": w.x, "y": w.y, "z": w.z,
                    })
            report = {
                "ok": ok, "error": error, "t": self.t, "count_sent": self.count_sent,
                "up_requests": self.up_requests, "up_items_sent": self.up_items_sent,
                "rb_requests": len(self.rb_requests),
                "rb_rerequests": len(self.rb_requests) - len(set(self.rb_requests)),
                "rb_received": len(self.rb_received),
                "rb_duplicates": len(self.rb_received) - len(set(self.rb_received)),
                "rb_max_in_flight": self.rb_max_in_flight, "items": items,
            }
            try:
                print(RESULT_MARKER + json.dumps(report), flush=True)
            except OSError:  # the driver is gone (broken pipe): just stop
                pass
            finally:
                self.mpstate.status.stop_event.set()

        def unload(self):
            if self.hooked is not None and self.master is not None:
                cb, args, kwargs = self.hooked
                self.master.mav.set_send_callback(cb, *(args or ()), **(kwargs or {}))
            super().unload()

    return PeerBenchModule


# ------------------------------------------------------------- the driver
def mavproxy_version():
    try:
        from importlib.metadata import PackageNotFoundError, version
        return version("MAVProxy")
    except PackageNotFoundError:
        return None


class MavproxyRun:
    """One MAVProxy subprocess in its own session, always killed on exit."""

    def __init__(self, cmd, env, cwd, verbose):
        self.proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     start_new_session=True, text=True, bufsize=1)
        self.lines = queue.Queue()
        self.tail = []
        self.ended = False                 # MAVProxy closed its output (it exited)
        self.verbose = verbose
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_result(self, deadline):
        """Return the plugin's report dict, or None if MAVProxy ended or time ran out."""
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                line = self.lines.get(timeout=min(left, 0.5))
            except queue.Empty:
                continue
            if line is None:
                self.ended = True
                return None
            if line.startswith(RESULT_MARKER):
                return json.loads(line[len(RESULT_MARKER):])
            self.tail = (self.tail + [line])[-20:]
            if self.verbose:
                print("mavproxy: " + line, file=sys.stderr, flush=True)

    def stop(self):
        """Let MAVProxy finish (it stops itself after reporting), else SIGTERM, then SIGKILL."""
        for sig, wait_s in ((None, 3), (signal.SIGTERM, 5), (signal.SIGKILL, 5)):
            if self.proc.poll() is not None:
                break
            if sig is not None:
                try:
                    os.killpg(self.proc.pid, sig)   # its own session: MAVProxy and nothing else
                except ProcessLookupError:
                    break
            try:
                self.proc.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                continue
        self.reader.join(timeout=2)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


def run(args):
    kind, host, port = parse_endpoint(args.endpoint)
    expected = read_waypoints(args.waypoints)
    compare_to = read_waypoints(args.expect) if args.expect else expected
    if any(c in os.path.abspath(args.waypoints) for c in ';"'):
        raise UsageError("the waypoints path must not contain ';' or '\"' (MAVProxy's command line)")
    version = mavproxy_version()
    if version is None:
        emit(None, 0, None, None, False, "MAVProxy is not installed (pip install MAVProxy)")
        return 2

    master = "%s:%s:%d" % (kind, host, port)
    here = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory(prefix="peer_mavproxy.") as home:
        env = dict(os.environ)
        env["PYTHONPATH"] = here + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        env["PYTHONUNBUFFERED"] = "1"
        env["PYTHONDONTWRITEBYTECODE"] = "1"   # no __pycache__ beside this file
        env["HOME"] = home
        env[CONFIG_ENV] = json.dumps({"waypoints": os.path.abspath(args.waypoints),
                                      "deadline_unix": time.time() + args.timeout,
                                      "settle": args.settle, "driver_pid": os.getpid()})
        cmd = [sys.executable, "-m", "MAVProxy.mavproxy", "--master", master,
               "--non-interactive", "--no-state", "--default-modules", "wp",
               "--cmd", "module load %s" % PLUGIN]
        run_ = MavproxyRun(cmd, env, home, args.verbose)
        try:
            # The plugin reports by the deadline itself (a timeout too); 5 s of grace for that.
            report = run_.wait_result(time.monotonic() + args.timeout + 5)
        finally:
            run_.stop()
    if report is None:
        if run_.ended:
            why = "MAVProxy exited (status %s)" % run_.proc.returncode
        else:
            why = "no result in time"
        emit(version, 0, None, None, False, "%s; last output: %s" % (why, " | ".join(run_.tail[-5:])))
        # MAVProxy gives up on a link it cannot open: no vehicle there, not a tool failure.
        no_link = any(line.startswith("Failed to connect") for line in run_.tail)
        return 2 if run_.ended and not no_link else 1

    t = report["t"]
    items = report["count_sent"] or 0
    upload_s = t["upload_end"] - t["upload_start"] if "upload_end" in t else None
    readback_s = t["readback_end"] - t["readback_start"] if "readback_end" in t else None
    if not report["ok"]:
        emit(version, items, upload_s, readback_s, False, report["error"])
        return 1
    diffs, one_unit_off = compare_items(compare_to, report["items"])
    detail = ("upload: %d items, %d requests from the vehicle, %d items sent; readback: %d "
              "MISSION_REQUEST_INT sent (%d re-requests), up to %d in flight, %d items received "
              "(%d duplicates); %d lat/lon values read back 1e-7 deg off" % (
                  items, report["up_requests"], report["up_items_sent"],
                  report["rb_requests"], report["rb_rerequests"],
                  report["rb_max_in_flight"], report["rb_received"], report["rb_duplicates"],
                  one_unit_off))
    if diffs:
        detail = "%d differences: %s; %s" % (len(diffs), "; ".join(diffs[:5]), detail)
    emit(version, items, upload_s, readback_s, not diffs, detail)
    return 0 if not diffs else 1


def main(argv=None):
    return peer_common.main(
        run, mavproxy_version, emit,
        "Time MAVProxy's mission upload (wp load) and readback (wp list) "
        "and check that the readback equals the file; prints one JSON line.",
        "after the first autopilot HEARTBEAT", "MAVProxy's output", argv)


if __name__ == "__main__":
    sys.exit(main())
