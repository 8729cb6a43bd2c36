#!/usr/bin/env python3
"""rclpy subscriber for `rioc play` of a recording with several topics (tests/bag_play.rs),
run inside a network namespace.

    bag_play_check.py --rioc BIN --bag BAG --expect EXPECTED.json [--rate R]

EXPECTED maps topic -> {"type": "pkg/msg/T", "count": n} for the topics that must be played;
"skipped" lists the topics that must be reported as skipped. Subscribes to each played topic
with a QoS matching what rioc recorded (cost weights reliable + transient local), runs
`rioc play`, and checks every message arrived and the skipped topics were named.
"""

import argparse
import importlib
import json
import subprocess
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def msg_class(type_name):
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rioc", required=True)
    ap.add_argument("--bag", required=True)
    ap.add_argument("--expect", required=True)
    ap.add_argument("--rate", type=float, default=20.0)
    a = ap.parse_args()
    expected = json.load(open(a.expect))
    rclpy.init()
    node = rclpy.create_node("rioc_bag_play_check")
    counts = {}
    for topic, want in expected["played"].items():
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        node.create_subscription(
            msg_class(want["type"]), topic,
            lambda m, t=topic: counts.__setitem__(t, counts.get(t, 0) + 1), qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    th = threading.Thread(target=ex.spin, daemon=True)
    th.start()
    time.sleep(1.0)
    out = subprocess.run([a.rioc, "play", a.bag, "--rate", str(a.rate), "--wait", "20"],
                         capture_output=True, text=True, timeout=180)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(
            counts.get(t, 0) < w["count"] for t, w in expected["played"].items()):
        time.sleep(0.2)
    ex.shutdown()
    th.join(timeout=10)
    node.destroy_node()
    rclpy.shutdown()
    checks = [("rioc play exits 0", out.returncode == 0, out.stdout.strip() + out.stderr.strip())]
    for topic, want in expected["played"].items():
        got = counts.get(topic, 0)
        checks.append((f"{topic} received", got == want["count"], f"{got} of {want['count']}"))
        checks.append((f"{topic} reported", f"on {topic} ({want['type']})" in out.stdout, ""))
    for topic in expected["skipped"]:
        checks.append((f"{topic} listed as skipped", f"skipped {topic} " in out.stdout,
                       out.stdout.strip()))
    for name, ok, detail in checks:
        print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}")
    failed = sum(1 for _, ok, _ in checks if not ok)
    print(f"play: {len(checks) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
