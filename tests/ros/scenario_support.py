"""What the rclpy scenarios (node_scenario.py, two_arms.py) share: the check list, waiting,
turning recorded messages into rclpy ones, and the exit code for a discovery that never
completed. The scripts run as `python tests/ros/SCRIPT.py`, so this folder is on sys.path."""

import time

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

RESULTS = []
# Exit code when our publishers never matched the node's subscription (DDS discovery did not
# complete in 30 s): the Rust test runs the scenario once more, since that is the one failure
# a second attempt can tell apart from a wrong result.
EXIT_NO_DISCOVERY = 3


class NoDiscovery(Exception):
    """The publishers never matched the node's subscription; the remaining checks are skipped."""


def no_discovery(node):
    """Prints what `node` has discovered (nodes, topics) for the CI log; a NoDiscovery to raise.
    A node missing from the list never completed participant discovery; a node listed
    without its topics lost part of its endpoint discovery."""
    print(f"discovered nodes: {sorted(node.get_node_names_and_namespaces())}", flush=True)
    print(f"discovered topics: {sorted(t for t, _ in node.get_topic_names_and_types())}",
          flush=True)
    return NoDiscovery()


def check(name, ok, detail=""):
    """Records one check and prints it as `ok   NAME: DETAIL` or `FAIL NAME: DETAIL`."""
    RESULTS.append(bool(ok))
    print(f"{'ok  ' if ok else 'FAIL'} {name}{': ' + detail if detail else ''}", flush=True)


def summary():
    """(passed, failed) over the checks so far."""
    passed = sum(RESULTS)
    return passed, len(RESULTS) - passed


def from_recording(d):
    """A sensor_msgs/JointState from a message decoded by mcap_ros2."""
    m = JointState()
    m.header.stamp = Time(sec=d.header.stamp.sec, nanosec=d.header.stamp.nanosec)
    m.header.frame_id = d.header.frame_id
    m.name = list(d.name)
    m.position = [float(v) for v in d.position]
    m.velocity = [float(v) for v in d.velocity]
    m.effort = [float(v) for v in d.effort]
    return m


def wait_started(log_path, timeout=30):
    """Waits until the rioc node logging to `log_path` has logged its start-up line, printed
    once all its topics and services exist; whether it did. rclpy must not join the domain
    before that: a Fast DDS participant that discovers a rioc node while the node is still
    creating its endpoints sometimes never learns some of them (its SEDP reader acknowledges
    them all, yet e.g. the joint-state subscription never matches). Measured on 2 cores under
    load: 6 of 80 two-arm runs without this wait, 0 of 80 with it."""
    def started():
        with open(log_path) as f:
            return " on domain " in f.read()
    return wait_for(started, timeout)


def wait_for(pred, timeout, step=0.05):
    """Polls `pred` every `step` s until it holds or `timeout` s have passed; its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()
