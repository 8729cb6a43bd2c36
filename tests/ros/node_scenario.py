"""rclpy (ROS 2 Jazzy) against `rioc node`, run inside a network namespace.

    python tests/ros/node_scenario.py --rioc BIN --bag BAG --movements 1,0,1,0 [--rate 2]

Starts the node, publishes bad JointStates (NaN, lengths that disagree with the names,
unknown joints, time going backwards, a burst of 1000 messages at once), then streams
the recording BAG (/joint_states) live on TOPIC (the node remapped there), first half with a reliable publisher, second half
best effort. Checks: one rioc_msgs/CostWeights per movement (MOVEMENTS: 1 = ends on the
bar, 0 = not), a JointTrajectory per identified one, diagnostics with the counters and the
drops, rosout lines saying why messages were dropped, a rioc_msgs/SubjectWeights after
each pointing movement (transient local, depth 1), the ~/reset_subject service
(std_srvs/Trigger) starting a new estimate, the node's parameters through the rcl parameter
services (listed, read, and refused when set), and a clean exit on Ctrl-C.
Prints one line per check and "N passed, M failed"; exits 1 if any failed.
"""

import argparse
import math
import os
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
from rcl_interfaces.msg import Log
from rioc_msgs.msg import CostWeights, SubjectWeights
from std_srvs.srv import Trigger
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from mcap_ros2.reader import read_ros2_messages
from scenario_support import (EXIT_NO_DISCOVERY, NoDiscovery, check, from_recording,
                              no_discovery, summary, wait_for, wait_started)

def stamp(t):
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def joint_state(t, names, pos):
    m = JointState()
    m.header.stamp = stamp(t)
    m.name = list(names)
    m.position = [float(p) for p in pos]
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rioc", required=True)
    ap.add_argument("--bag", required=True)
    ap.add_argument("--movements", required=True)
    ap.add_argument("--rate", type=float, default=2.0)
    ap.add_argument("--log", default="node.log")
    ap.add_argument("--topic", default="/joint_states",
                    help="where to publish (the node is remapped there with -r)")
    a = ap.parse_args()
    expected = [m == "1" for m in a.movements.split(",")]

    recording = [(m.log_time_ns, from_recording(m.ros_msg))
                 for m in read_ros2_messages(a.bag, ["/joint_states"])]
    check("recording read", len(recording) > 100, f"{len(recording)} messages")

    log = open(a.log, "w")
    node_proc = subprocess.Popen(
        [a.rioc, "node", "--ros-args", "--params-file", "config/node.yaml",
         "-p", "diagnostics_period_s:=0.5", "-r", f"/joint_states:={a.topic}"],
        stdout=log, stderr=subprocess.STDOUT)

    check("node started", wait_started(a.log))
    rclpy.init()
    node = rclpy.create_node("rioc_scenario")
    got = {"cw": [], "traj": [], "diag": [], "rosout": [], "sw": [], "straj": []}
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
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(CostWeights, "/rioc/cost_weights", keep("cw"), latched)
    node.create_subscription(JointTrajectory, "/rioc/reconstruction", keep("traj"), reliable)
    node.create_subscription(DiagnosticArray, "/diagnostics", keep("diag"), reliable)
    node.create_subscription(Log, "/rosout", keep("rosout"), reliable)
    latest = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(SubjectWeights, "/rioc/subject_weights", keep("sw"), latest)
    node.create_subscription(JointTrajectory, "/rioc/subject_reconstruction", keep("straj"),
                             reliable)
    reset_client = node.create_client(Trigger, "/rioc/reset_subject")
    list_client = node.create_client(ListParameters, "/rioc/list_parameters")
    get_client = node.create_client(GetParameters, "/rioc/get_parameters")
    set_client = node.create_client(SetParameters, "/rioc/set_parameters")
    pub_rel = node.create_publisher(JointState, a.topic, reliable)
    pub_be = node.create_publisher(JointState, a.topic, best_effort)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()

    try:
        matched = wait_for(lambda: pub_rel.get_subscription_count() > 0
                           and pub_be.get_subscription_count() > 0, 30)
        check(f"node subscribes to {a.topic} (reliable and best-effort publishers)", matched)
        if not matched:
            raise no_discovery(node)
        check("node is running", node_proc.poll() is None)
        time.sleep(0.5)

        # Bad messages, stamped before the recording.
        t0 = recording[0][1].header.stamp.sec + recording[0][1].header.stamp.nanosec * 1e-9
        names = ["shoulder", "elbow"]
        q0 = list(recording[0][1].position)
        q0 = [q0[recording[0][1].name.index("shoulder")], q0[recording[0][1].name.index("elbow")]]
        t = t0 - 10.0  # room for 20 batches of 0.25 s before the recording

        def node_logged_a_drop():
            with lock:
                return any("is NaN" in l.msg for l in got["rosout"] if l.name == "rioc")

        # The node's best-effort reader may match our writer a little after rclpy sees the
        # subscription (slow on a loaded machine): repeat the bad batch until the node has
        # reported a drop on rosout (at most ~10 s).
        for _attempt in range(20):
            for _ in range(5):
                pub_rel.publish(joint_state(t, names, q0)); t += 0.01
                pub_rel.publish(joint_state(t, names, [math.nan, q0[1]])); t += 0.01
                pub_rel.publish(joint_state(t, names, [q0[0]])); t += 0.01
                pub_rel.publish(joint_state(t, ["hip", "knee"], q0)); t += 0.01
                pub_rel.publish(joint_state(t - 0.5, names, q0)); t += 0.01
                time.sleep(0.02)
            if wait_for(node_logged_a_drop, 0.5):
                break
        burst = [joint_state(t + k * 1e-4, names, q0) for k in range(1000)]
        for m in burst:
            pub_rel.publish(m)
        time.sleep(1.0)
        check("node survives bad messages and a burst of 1000", node_proc.poll() is None)

        # The recording, live at `rate` times its speed.
        start = time.monotonic()
        first = recording[0][0]
        half = len(recording) // 2
        for k, (log_time, msg) in enumerate(recording):
            due = (log_time - first) * 1e-9 / a.rate
            left = due - (time.monotonic() - start)
            if left > 0:
                time.sleep(left)
            (pub_rel if k < half else pub_be).publish(msg)
        check("recording streamed", True, f"{len(recording)} messages in "
              f"{time.monotonic() - start:.1f} s")

        # Results: one CostWeights per movement, within a minute.
        wait_for(lambda: len(got["cw"]) >= len(expected), 60)
        time.sleep(1.0)
        with lock:
            cws = sorted(got["cw"], key=lambda m: m.segment_id)
        check("one CostWeights per movement", len(cws) == len(expected),
              f"{len(cws)} for {len(expected)} movements")
        for m, to_bar in zip(cws, expected):
            desc = (f"segment {m.segment_id} status {m.status} reason '{m.reason}' "
                    f"weights {[round(w, 3) for w in m.weights]}")
            if to_bar:
                ok = (m.status in (CostWeights.STATUS_CONVERGED, CostWeights.STATUS_MAX_ITERATIONS)
                      and len(m.weights) == 7 and abs(sum(m.weights) - 1.0) < 1e-6
                      and len(m.cost_names) == 7 and m.method == "rioc"
                      and m.rmse_deg < 2.0)
            else:
                ok = m.status == CostWeights.STATUS_REJECTED and "from the bar" in m.reason
            check(f"CostWeights {m.segment_id} ({'pointing' if to_bar else 'return'})", ok, desc)
        ids = [m.segment_id for m in cws]
        check("segment ids distinct", len(set(ids)) == len(ids), str(ids))
        identified = sum(1 for m in cws if m.status in (0, 1))
        with lock:
            trajs = list(got["traj"])
        check("a JointTrajectory per identified movement", len(trajs) == identified,
              f"{len(trajs)} trajectories, {identified} identified")
        check("trajectories name the joints",
              all(list(tr.joint_names) == ["shoulder", "elbow"] and len(tr.points) > 10
                  for tr in trajs))

        # The person's estimate: one SubjectWeights per movement (depth 1 keeps the latest
        # for late joiners; this subscriber was there from the start).
        wait_for(lambda: len(got["sw"]) >= len(expected), 60)
        with lock:
            sws = list(got["sw"])
        check("a SubjectWeights per movement", len(sws) == len(expected),
              f"{len(sws)} for {len(expected)} movements")
        pointing_ids = [m.segment_id for m, b in zip(cws, expected) if b]
        if sws:
            last = sws[-1]
            desc = (f"estimate {last.estimate_id}, {last.movements_used} movements, used "
                    f"{list(last.used_segment_ids)}, excluded {list(last.excluded_segment_ids)}"
                    f" {list(last.excluded_reasons)}, weights "
                    f"{[round(w, 3) for w in last.weights]}")
            # A change of person (inconsistent movement) may start a new estimate: the
            # last one pools a subset of the pointing movements; every pointing movement
            # was pooled or excluded (with its reason) by some update.
            seen = {i for m in sws for i in list(m.used_segment_ids) + list(m.excluded_segment_ids)}
            ok = (len(last.cost_names) == 7 and len(last.weights) == 7
                  and abs(sum(last.weights) - 1.0) < 1e-6 and len(last.weight_std) == 7
                  and len(last.covariance) == 49
                  and set(last.used_segment_ids) <= set(pointing_ids)
                  and last.movements_used == len(last.used_segment_ids) >= 1
                  and set(pointing_ids) <= seen
                  and len(last.excluded_segment_ids) == len(last.excluded_reasons))
            check("SubjectWeights pools the pointing movements", ok, desc)
            check("SubjectWeights names each excluded movement's reason",
                  all(r for r in last.excluded_reasons), str(list(last.excluded_reasons)))
            check("SubjectWeights updates in segment order",
                  [m.last_segment_id for m in sws] == sorted(m.last_segment_id for m in sws),
                  str([m.last_segment_id for m in sws]))
        with lock:
            strajs = list(got["straj"])
        check("a subject reconstruction per pooled update",
              len(strajs) >= 1 and all(len(tr.points) > 10 for tr in strajs),
              f"{len(strajs)} trajectories")

        # ~/reset_subject starts a new estimate, published at once.
        check("reset_subject service available", reset_client.wait_for_service(timeout_sec=20))
        before = sws[-1].estimate_id if sws else 0
        future = reset_client.call_async(Trigger.Request())
        wait_for(lambda: future.done(), 20)
        resp = future.result() if future.done() else None
        check("reset_subject answers success", resp is not None and resp.success,
              resp.message if resp else "no answer")
        wait_for(lambda: len(got["sw"]) > len(sws), 20)
        with lock:
            after = got["sw"][-1] if got["sw"] else None
        check("reset publishes a new, empty estimate",
              after is not None and after.estimate_id == before + 1
              and after.movements_used == 0 and len(after.weights) == 0,
              f"estimate {after.estimate_id if after else None}")

        # Its parameters, read-only, through the rcl parameter services (`ros2 param`).
        def call(client, request):
            if not client.wait_for_service(timeout_sec=20):
                return None
            future = client.call_async(request)
            wait_for(lambda: future.done(), 20)
            return future.result() if future.done() else None

        listed = call(list_client, ListParameters.Request())
        names = list(listed.result.names) if listed else []
        check("list_parameters names the node's parameters",
              {"bar_x", "segmenter.onset_sigmas", "pool.window", "fit.model_tolerance_deg"}
              <= set(names), f"{len(names)} names")
        values = call(get_client, GetParameters.Request(names=["bar_x", "segmenter.joint_names"]))
        values = list(values.values) if values else []
        check("get_parameters gives the values the node runs with",
              len(values) == 2 and values[0].type == ParameterType.PARAMETER_DOUBLE
              and values[0].double_value == 0.55
              and list(values[1].string_array_value) == ["shoulder", "elbow"],
              str([(v.type, v.double_value, list(v.string_array_value)) for v in values]))
        change = Parameter(name="bar_x", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=0.7))
        refused = call(set_client, SetParameters.Request(parameters=[change]))
        results = list(refused.results) if refused else []
        check("set_parameters is refused with how to change one",
              len(results) == 1 and not results[0].successful
              and "--ros-args -p" in results[0].reason,
              results[0].reason if results else "no answer")

        with lock:
            diags = list(got["diag"])
        values = {}
        if diags:
            values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        check("diagnostics published", len(diags) > 0 and
              diags[-1].status[0].name == "/rioc: identification", f"{len(diags)} messages")
        for key in ["queue_length", "segments_seen", "identified", "rejected", "failed",
                    "last_solve_time_s", "noise_deg_shoulder", "noise_deg_elbow"]:
            check(f"diagnostics has {key}", key in values, values.get(key, "missing"))
        check("diagnostics count segments", values.get("segments_seen") == str(len(expected)),
              values.get("segments_seen", "missing"))
        for key in ["dropped_non_finite", "dropped_length_mismatch", "dropped_missing_joint",
                    "dropped_time_not_increasing"]:
            check(f"diagnostics count {key}", int(values.get(key, "0")) > 0, values.get(key))

        with lock:
            logs = [l.msg for l in got["rosout"] if l.name == "rioc"]
        for needle in ["is NaN", "position values for 2 joint names",
                       "joint 'shoulder' is missing (message has: hip, knee)",
                       "is not after the previous sample's"]:
            check(f"rosout says why: {needle}", any(needle in l for l in logs))
        check("rosout reports segments", any(l.startswith("segment ") for l in logs))
    except NoDiscovery:
        pass
    finally:
        if node_proc.poll() is None:
            node_proc.send_signal(signal.SIGINT)
        try:
            code = node_proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            node_proc.kill()
            code = "killed after 30 s"
        executor.shutdown()
        spinner.join(timeout=10)
        node.destroy_node()
        rclpy.shutdown()
        log.close()
    text = open(a.log).read()
    check("node exits cleanly on Ctrl-C", code == 0, f"exit {code}")
    check("node prints its final counts", "done:" in text)
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    check(f"node runs on ROS_DOMAIN_ID {domain} with the remapped input",
          f"on domain {domain}: {a.topic} ->" in text)
    passed, failed = summary()
    print(f"scenario: {passed} passed, {failed} failed", flush=True)
    if failed:
        print("---- node log ----")
        print(text[-6000:])
    if not matched:
        return EXIT_NO_DISCOVERY
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
