"""Two rioc nodes in one DDS domain, one per arm (`__ns:=/left`, `__ns:=/right`), run inside
a network namespace.

    python tests/ros/two_arms.py --rioc BIN --left BAG --left-movements 1,0 \
        --right BAG --right-movements 1,0,1,0 [--rate 4]

Starts both nodes with only `-r __ns:=...` (no topic remapping), waits for their start-up
lines (scenario_support.wait_started), streams the LEFT recording on /left/joint_states and
the RIGHT one on /right/joint_states with two rclpy publishers at the same time, and checks
that each node publishes one CostWeights per movement of its own arm only (on
/left/rioc/cost_weights and /right/rioc/cost_weights), a SubjectWeights per movement on its
own ~/subject_weights, and diagnostics named by its fully qualified name on the shared
/diagnostics. Prints one line per check; exits 1 if any failed.
"""

import argparse
import copy
import signal
import subprocess
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rioc_msgs.msg import CostWeights, SubjectWeights
from sensor_msgs.msg import JointState
from mcap_ros2.reader import read_ros2_messages
from scenario_support import (EXIT_NO_DISCOVERY, NoDiscovery, check, from_recording,
                              no_discovery, summary, wait_for, wait_started)

ARMS = ["left", "right"]


def accepted(got, lock, arm):
    """Messages the node of `arm` has accepted, from its latest diagnostics (0 before any)."""
    with lock:
        diags = [d for d in got["diag"] if d.status and d.status[0].name == f"/{arm}/rioc: identification"]
    if not diags:
        return 0
    values = {kv.key: kv.value for kv in diags[-1].status[0].values}
    return int(values.get("messages_accepted", "0"))


def warm_up(pub, first, is_ready, timeout=5.0):
    """Publishes the recording's first (rest) sample, stamped 5 s before it and later, until
    the node has accepted one: its best-effort reader may match our writer after rclpy sees
    the subscription (slow on a loaded machine). Stamps stay >= 1 s before the recording."""
    stamp = first.header.stamp.sec + first.header.stamp.nanosec * 1e-9 - 5.0
    end = time.monotonic() + timeout
    while time.monotonic() < end and not is_ready():
        msg = copy.deepcopy(first)
        msg.header.stamp = Time(sec=int(stamp), nanosec=int((stamp % 1.0) * 1e9))
        pub.publish(msg)
        stamp += 0.01
        time.sleep(0.02)
    return is_ready()


def stream(pub, recording, rate):
    start = time.monotonic()
    first = recording[0][0]
    for log_time, msg in recording:
        left = (log_time - first) * 1e-9 / rate - (time.monotonic() - start)
        if left > 0:
            time.sleep(left)
        pub.publish(msg)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rioc", required=True)
    ap.add_argument("--left", required=True)
    ap.add_argument("--left-movements", required=True)
    ap.add_argument("--right", required=True)
    ap.add_argument("--right-movements", required=True)
    ap.add_argument("--rate", type=float, default=4.0)
    ap.add_argument("--log-dir", default=".")
    a = ap.parse_args()
    bags = {"left": a.left, "right": a.right}
    expected = {"left": a.left_movements.split(","), "right": a.right_movements.split(",")}
    recordings = {arm: [(m.log_time_ns, from_recording(m.ros_msg))
                        for m in read_ros2_messages(bags[arm], ["/joint_states"])]
                  for arm in ARMS}

    procs, logs = {}, {}
    for arm in ARMS:
        logs[arm] = open(f"{a.log_dir}/node_{arm}.log", "w")
        procs[arm] = subprocess.Popen(
            [a.rioc, "node", "--ros-args", "--params-file", "config/node.yaml",
             "-p", "diagnostics_period_s:=0.5", "-r", f"__ns:=/{arm}"],
            stdout=logs[arm], stderr=subprocess.STDOUT)

    started = {arm: wait_started(f"{a.log_dir}/node_{arm}.log") for arm in ARMS}
    rclpy.init()
    node = rclpy.create_node("rioc_two_arms")
    got = {(arm, k): [] for arm in ARMS for k in ("cw", "sw")}
    got["diag"] = []
    lock = threading.Lock()

    def keep(key):
        def cb(msg):
            with lock:
                got[key].append(msg)
        return cb

    latched = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {}
    for arm in ARMS:
        node.create_subscription(CostWeights, f"/{arm}/rioc/cost_weights",
                                 keep((arm, "cw")), latched)
        node.create_subscription(SubjectWeights, f"/{arm}/rioc/subject_weights",
                                 keep((arm, "sw")), reliable)
        pubs[arm] = node.create_publisher(JointState, f"/{arm}/joint_states", reliable)
    node.create_subscription(DiagnosticArray, "/diagnostics", keep("diag"), reliable)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    codes = {}
    discovered = True
    try:
        for arm in ARMS:
            check(f"/{arm}/rioc started", started[arm])
        for arm in ARMS:
            matched = wait_for(lambda: pubs[arm].get_subscription_count() > 0, 30)
            check(f"/{arm}/rioc subscribes to /{arm}/joint_states", matched)
            discovered = discovered and matched
        if not discovered:
            raise no_discovery(node)
        for arm in ARMS:
            check(f"/{arm}/rioc accepts joint states before the recording",
                  warm_up(pubs[arm], recordings[arm][0][1],
                          lambda arm=arm: accepted(got, lock, arm) > 0))
        threads = [threading.Thread(target=stream, args=(pubs[arm], recordings[arm], a.rate))
                   for arm in ARMS]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for arm in ARMS:
            n = len(expected[arm])
            wait_for(lambda: len(got[(arm, "cw")]) >= n and len(got[(arm, "sw")]) >= n, 60)
        time.sleep(1.5)
        with lock:
            for arm in ARMS:
                cws = sorted(got[(arm, "cw")], key=lambda m: m.segment_id)
                statuses = [m.status for m in cws]
                want = [m == "1" for m in expected[arm]]
                check(f"/{arm}: one CostWeights per movement of its own arm",
                      len(cws) == len(want), f"{len(cws)} for {len(want)} movements")
                ok = len(cws) == len(want) and all(
                    (s in (CostWeights.STATUS_CONVERGED, CostWeights.STATUS_MAX_ITERATIONS))
                    == w for s, w in zip(statuses, want))
                check(f"/{arm}: pointing movements identified, returns rejected", ok,
                      str(statuses))
                sws = got[(arm, "sw")]
                check(f"/{arm}: a SubjectWeights per movement", len(sws) == len(want),
                      f"{len(sws)}")
                if sws:
                    # Segment ids count this node's own movements only.
                    ok = (1 <= sws[-1].movements_used <= sum(want)
                          and all(m.last_segment_id < len(want) for m in sws))
                    check(f"/{arm}: its estimate pools its own pointing movements only", ok,
                          f"{sws[-1].movements_used} of {sum(want)}, last ids "
                          f"{[m.last_segment_id for m in sws]}")
            names = {s.name for d in got["diag"] for s in d.status}
        for arm in ARMS:
            check(f"diagnostics of /{arm}/rioc", f"/{arm}/rioc: identification" in names,
                  str(sorted(names)))
    except NoDiscovery:
        pass
    finally:
        for arm in ARMS:
            if procs[arm].poll() is None:
                procs[arm].send_signal(signal.SIGINT)
        for arm in ARMS:
            try:
                codes[arm] = procs[arm].wait(timeout=30)
            except subprocess.TimeoutExpired:
                procs[arm].kill()
                codes[arm] = "killed after 30 s"
            logs[arm].close()
        executor.shutdown()
        spinner.join(timeout=10)
        node.destroy_node()
        rclpy.shutdown()
    for arm in ARMS:
        text = open(f"{a.log_dir}/node_{arm}.log").read()
        check(f"/{arm}/rioc exits cleanly", codes[arm] == 0, f"exit {codes[arm]}")
        check(f"/{arm}/rioc reads /{arm}/joint_states",
              f"node /{arm}/rioc on domain" in text and f"/{arm}/joint_states ->" in text)
    passed, failed = summary()
    print(f"two arms: {passed} passed, {failed} failed", flush=True)
    if failed:
        for arm in ARMS:
            print(f"---- node {arm} log ----")
            print(open(f"{a.log_dir}/node_{arm}.log").read()[-4000:])
    if not discovered:
        return EXIT_NO_DISCOVERY
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
