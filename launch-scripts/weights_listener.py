#!/usr/bin/env python3
"""Prints what rioc identifies: per-movement CostWeights and the pooled SubjectWeights.

    python3 weights_listener.py [--ros-args -r __ns:=/left] [--count N]

Needs rclpy and rioc_msgs (README: "Use it from your ROS 2 system"). Topic names are
relative, so they follow the namespace like rioc's own (default: /rioc/cost_weights).
With --count N it exits after N CostWeights messages.
"""
import sys

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rioc_msgs.msg import CostWeights, SubjectWeights

# rioc publishes both reliable + transient local: a late joiner gets the latest ones.
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def weights_text(names, weights, std):
    return ", ".join(f"{n}={w:.3f}±{s:.3f}" for n, w, s in zip(names, weights, std))


def main():
    args = rclpy.utilities.remove_ros_args(sys.argv)[1:]
    count = int(args[args.index("--count") + 1]) if "--count" in args else 0
    rclpy.init()
    node = rclpy.create_node("weights_listener")
    seen = []

    def on_movement(m):
        seen.append(m.segment_id)
        print(f"movement {m.segment_id} (status {m.status}, rmse {m.rmse_deg:.2f} deg): "
              f"{weights_text(m.cost_names, m.weights, m.weight_std)}", flush=True)

    def on_subject(m):
        print(f"person, estimate {m.estimate_id} over {m.movements_used} movements "
              f"(condition {m.condition:.0f}): "
              f"{weights_text(m.cost_names, m.weights, m.weight_std)}", flush=True)

    node.create_subscription(CostWeights, "rioc/cost_weights", on_movement, LATCHED)
    node.create_subscription(SubjectWeights, "rioc/subject_weights", on_subject, LATCHED)
    while rclpy.ok() and (count == 0 or len(seen) < count):
        rclpy.spin_once(node, timeout_sec=0.5)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
