#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# Parses rfcamd's /metrics with prometheus_client's text parser (python3-prometheus-client) and checks
# the families the live view's issue names: histograms of extraction time and latency, drops by cause,
# clients. Usage: check_metrics.py METRICS.txt
import math
import sys

from prometheus_client.parser import text_string_to_metric_families

text = open(sys.argv[1], encoding="utf-8").read()
families = {f.name: f for f in text_string_to_metric_families(text)}
problems = []


def need(name, kind):
    f = families.get(name)
    if f is None:
        problems.append(f"{name}: missing")
    elif f.type != kind:
        problems.append(f"{name}: type {f.type}, expected {kind}")
    return f


for name in ("rfcam_extraction_seconds", "rfcam_latency_seconds", "rfcam_http_live_encode_seconds"):
    f = need(name, "histogram")
    if f is None:
        continue
    buckets = [(s.labels["le"], s.value) for s in f.samples if s.name == name + "_bucket"]
    count = [s.value for s in f.samples if s.name == name + "_count"]
    values = [v for _, v in buckets]
    if not buckets or buckets[-1][0] != "+Inf":
        problems.append(f"{name}: no +Inf bucket")
    elif values != sorted(values) or not count or values[-1] != count[0]:
        problems.append(f"{name}: buckets not cumulative or +Inf != count")
    elif name != "rfcam_http_live_encode_seconds" and count[0] < 10:
        problems.append(f"{name}: only {count[0]} observations")
# prometheus_client names counter families without their _total suffix.
drops = need("rfcam_frames_dropped", "counter")
if drops is not None:
    causes = {s.labels.get("cause") for s in drops.samples}
    for c in ("sensor_gap", "untagged", "ambiguous", "bad_flash", "counter_mismatch", "overrun", "held"):
        if c not in causes:
            problems.append(f"rfcam_frames_dropped_total: no cause {c}")
for name, kind in (("rfcam_tcp_clients_connected", "gauge"), ("rfcam_http_connections_open", "gauge"), ("rfcam_http_viewers", "gauge"),
                   ("rfcam_frames_published", "counter"), ("rfcam_up", "gauge")):
    need(name, kind)
for f in families.values():
    for s in f.samples:
        if math.isnan(s.value):
            problems.append(f"{s.name}: NaN")
up = families.get("rfcam_up")
if up is not None and up.samples[0].value != 1:
    problems.append("rfcam_up is not 1")
for p in problems:
    print("metrics: " + p)
print(f"metrics: {len(families)} families parsed" + ("" if problems else ", all expected ones present"))
sys.exit(1 if problems else 0)
