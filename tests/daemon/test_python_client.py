# SPDX-License-Identifier: MIT
"""clients/python/rfcam_client.py: get_poses() against a scripted server (not_ready, then POSES;
disabled) and against the built rfcamd on the virtual rig's bin with [picking] on and off.

Usage: test_python_client.py "RFCAMD_CMD" SOURCE_DIR   (CTest passes both)
"""
import json
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import unittest

RFCAMD_CMD = sys.argv[1] if len(sys.argv) > 1 else "build/release/appliance/rfcamd/rfcamd"
SOURCE_DIR = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "..")
sys.path.insert(0, os.path.join(SOURCE_DIR, "clients", "python"))
import rfcam_client as rc  # noqa: E402


class ScriptedServer:
    """Answers each GET_POSES with the next (type, payload) of `replies` (the last repeats)."""

    def __init__(self, replies):
        self.replies = replies
        self.asked = 0
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.port = self.listener.getsockname()[1]
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        conn, _ = self.listener.accept()
        self.listener.close()
        with conn:
            while True:
                head = b""
                while len(head) < 16:
                    chunk = conn.recv(16 - len(head))
                    if not chunk:
                        return
                    head += chunk
                magic, _v, msg_type, rid, n = struct.unpack("<IHHII", head)
                assert magic == rc.MAGIC and msg_type == rc.GET_POSES and n == 0, (magic, msg_type, n)
                t, p = self.replies[min(self.asked, len(self.replies) - 1)]
                self.asked += 1
                conn.sendall(struct.pack("<IHHII", rc.MAGIC, 1, t, rid, len(p)) + p)


def error(code, text):
    return rc.ERROR, struct.pack("<HH", code, 0) + text.encode()


POSES_DOC = {"frame_id": 7, "timestamp_ns": 123, "compute_ms": 812.5, "models": ["flange-shaft"],
             "detections": [{"model": "flange-shaft", "score": 0.5, "x_mm": 1.5, "y_mm": -2.0, "z_mm": 470.0,
                             "roll_deg": 1.0, "pitch_deg": 2.0, "yaw_deg": 3.0, "u_px": 160.0, "v_px": 118.5}]}


class ScriptedTest(unittest.TestCase):
    def test_not_ready_then_poses(self):
        s = ScriptedServer([error(rc.E_NOT_READY, "no poses yet"), error(rc.E_NOT_READY, "no poses yet"),
                            (rc.POSES, json.dumps(POSES_DOC).encode())])
        c = rc.Client("127.0.0.1", s.port)
        with self.assertRaises(rc.ServerError) as e:
            c.get_poses()  # no wait: not_ready is raised
        self.assertEqual(e.exception.code, rc.E_NOT_READY)
        self.assertEqual(e.exception.message, "no poses yet")
        self.assertIsInstance(e.exception, rc.ProtocolError)  # what older callers catch
        self.assertEqual(c.get_poses(wait=5.0), POSES_DOC)
        self.assertEqual(s.asked, 3)
        c.close()

    def test_disabled_is_not_retried(self):
        s = ScriptedServer([error(rc.E_DISABLED, "picking is disabled in rfcamd.toml")])
        c = rc.Client("127.0.0.1", s.port)
        t0 = time.monotonic()
        with self.assertRaises(rc.ServerError) as e:
            c.get_poses(wait=5.0)
        self.assertLess(time.monotonic() - t0, 2.0)
        self.assertEqual(e.exception.code, rc.E_DISABLED)
        self.assertEqual(s.asked, 1)
        c.close()


class Daemon:
    """The built rfcamd on the virtual rig (320x240, bin), on a port it picks; stopped with SIGTERM."""

    def __init__(self, extra):
        self.dir = tempfile.mkdtemp(prefix="rfcam-pyclient-")
        cfg = os.path.join(self.dir, "rfcamd.toml")
        with open(cfg, "w") as f:
            f.write('[camera]\nbackend = "virtual-rig"\nwidth = 320\nheight = 240\nfps = 15.0\n'
                    '[rig]\nfile = "%s/config/rig-8.toml"\n[server]\nport = 0\n[http]\nenabled = false\n'
                    '[health]\nlog_interval_s = 0\n%s' % (os.path.abspath(SOURCE_DIR), extra))
        self.log = os.path.join(self.dir, "log.txt")
        with open(self.log, "w") as out:
            self.proc = subprocess.Popen("exec %s --config '%s'" % (RFCAMD_CMD, cfg), shell=True,
                                         stdout=out, stderr=subprocess.STDOUT)
        self.port = None
        deadline = time.monotonic() + 30
        while self.port is None and time.monotonic() < deadline and self.proc.poll() is None:
            with open(self.log) as f:
                m = re.search(r"listening on 127\.0\.0\.1:(\d+)", f.read())
            if m:
                self.port = int(m.group(1))
            time.sleep(0.05)
        if not self.port:
            with open(self.log) as f:
                raise AssertionError("rfcamd did not start: " + f.read())

    def stop(self):
        self.proc.terminate()
        rc_ = self.proc.wait(timeout=10)
        shutil.rmtree(self.dir, ignore_errors=True)
        return rc_


class DaemonTest(unittest.TestCase):
    def test_poses_from_rfcamd(self):
        d = Daemon('[picking]\nenabled = true\nmodels = ["flange-shaft"]\n')
        try:
            c = rc.Client("127.0.0.1", d.port)
            poses = c.get_poses(wait=120.0)  # about a second here; far longer under sanitizers
            self.assertGreaterEqual(poses["frame_id"], 1)
            self.assertEqual(poses["models"], ["flange-shaft"])
            self.assertGreater(poses["compute_ms"], 0)
            self.assertGreater(poses["timestamp_ns"], 0)
            self.assertTrue(poses["detections"])
            for det in poses["detections"]:
                self.assertEqual(det["model"], "flange-shaft")
                self.assertTrue(0 < det["score"] <= 1)
                self.assertTrue(300 < det["z_mm"] < 700)
                self.assertTrue(0 <= det["u_px"] < 320 and 0 <= det["v_px"] < 240)
                for k in ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg", "cost_px", "coverage", "rotation"):
                    self.assertIn(k, det)
            status = c.status()
            self.assertTrue(status["picking"]["enabled"])
            self.assertGreaterEqual(status["picking"]["results"], 1)
            c.close()
        finally:
            self.assertEqual(d.stop(), 0)

    def test_disabled_rfcamd(self):
        d = Daemon("")
        try:
            c = rc.Client("127.0.0.1", d.port)
            with self.assertRaises(rc.ServerError) as e:
                c.get_poses(wait=5.0)
            self.assertEqual(e.exception.code, rc.E_DISABLED)
            self.assertIn("picking is disabled", e.exception.message)
            self.assertFalse(c.status()["picking"]["enabled"])  # the connection stays open
            c.close()
        finally:
            self.assertEqual(d.stop(), 0)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
