#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Example: print device info, take 30 edge frames, report rate and edge pixels, write the last as PGM."""
import argparse
import time

from rfcam_client import RLE, Client

ap = argparse.ArgumentParser(description=__doc__)
ap.add_argument("--host", default="127.0.0.1")
ap.add_argument("--port", type=int, default=7878)
ap.add_argument("--frames", type=int, default=30)
ap.add_argument("--out", default="edges.pgm", help="last label map as a PGM (labels 0..8, scaled x30)")
args = ap.parse_args()

c = Client(args.host, args.port)
info = c.info()
print("device: %dx%d at %s fps, %d LEDs, %s" % (info["width"], info["height"], info["fps"], len(info["rig"]["leds"]), info["camera"]))
t0 = time.monotonic()
last = None
for f in c.frames(args.frames, encoding=RLE):
    edges = sum(1 for v in f.labels if v)
    print("frame %(frame_id)d  M1 #%(m1_sequence)d  M2 #%(m2_sequence)d  extraction %(extraction_us)d us  dropped %(dropped_frames)d" % f.meta,
          " edge pixels", edges)
    last = f
dt = time.monotonic() - t0
print("%.1f frames/s" % (args.frames / dt))
with open(args.out, "wb") as out:
    out.write(b"P5 %d %d 255\n" % (last.width, last.height))
    out.write(bytes(min(255, v * 30) for v in last.labels))
print("wrote", args.out)
print("status:", c.status()["dropped"])
