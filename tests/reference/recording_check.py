#!/usr/bin/env python3
"""Checks a recording made by `rioc synth-bag` against its truth file, with readers and
kinematics we did not write (tests/recording.rs).

  recording_check.py BAG.mcap TRUTH.json L1 L2

Decodes every /joint_states message with `mcap` + `mcap-ros2-support` (schema text from the
bag) and checks, independently of rioc's reader:
- message count, joint names, header stamps equal to log and publish times, uniform
  spacing of 1/rate, strictly increasing;
- the extra joint is constant;
- per movement, from the noisy angles alone: the rest before each movement averages to its
  `q_start`, the rest after it to its `q_end`; the fingertip of the mean rest posture after
  a pointing movement is on the bar, after a return it is away from it;
- the noise of the rests has the stated standard deviation.
Prints a JSON summary; exit 1 on any error.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def fingertip(q, l1, l2):
    return (
        l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
        l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1]),
    )


def main(bag_path, truth_path, l1, l2):
    truth = json.load(open(truth_path))
    scen = truth["scenario"]
    errors = []
    t_log, t_stamp, q, extra = [], [], [], []
    names = truth["joint_names"]
    shoulder, elbow = scen["joint_names"]
    with open(bag_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(topics=[truth["topic"]]):
            if schema.name != "sensor_msgs/msg/JointState":
                errors.append(f"schema {schema.name}")
                break
            if list(msg.name) != names:
                errors.append(f"names {list(msg.name)} != {names}")
                break
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if stamp != message.log_time or message.publish_time != message.log_time:
                errors.append(f"stamp {stamp} vs log {message.log_time} publish {message.publish_time}")
                break
            pos = dict(zip(msg.name, msg.position))
            t_log.append(message.log_time)
            t_stamp.append(stamp)
            q.append((pos[shoulder], pos[elbow]))
            extra_names = [n for n in names if n not in (shoulder, elbow)]
            extra.append([pos[n] for n in extra_names])
    if len(q) != truth["messages"]:
        errors.append(f"{len(q)} messages, truth says {truth['messages']}")
    t_log = np.array(t_log, dtype=np.int64)
    q = np.array(q)
    steps = np.diff(t_log)
    step_ns = 1e9 / truth["rate_hz"]
    if len(steps) and (steps.min() <= 0 or np.abs(steps - step_ns).max() > 1.0):
        errors.append(f"log time steps {steps.min()}..{steps.max()} ns, expected {step_ns}")
    if t_log[0] != round(truth["start_time"] * 1e9):
        errors.append(f"first stamp {t_log[0]} != start_time {truth['start_time']}")
    extra = np.array(extra)
    if extra.size and np.ptp(extra, axis=0).max() != 0.0:
        errors.append("the extra joint is not constant")

    t = (t_log - t_log[0]) * 1e-9
    sigma = math.radians(truth["noise_deg"])
    bar_x = truth["bar_x"]
    residuals = []
    checked = []
    for m in truth["movements"]:
        # Rests: before the movement (rest_before, or rest_on_bar before a return) and after.
        before = scen["rest_before"] if m["kind"] == "pointing" else scen["rest_on_bar"]
        windows = {
            "before": (m["start"] - before + 1e-6, m["start"] + 1e-6, m["q_start"]),
            "after": (m["end"] - 1e-6, m["end"] + min(scen["rest_on_bar"], scen["rest_before"], scen["final_rest"]) - 1e-6, m["q_end"]),
        }
        for side, (a, b, q_ref) in windows.items():
            sel = (t >= a) & (t <= b)
            n = int(sel.sum())
            if n < 10:
                errors.append(f"movement {m['id']} {side}: only {n} rest samples")
                continue
            mean = q[sel].mean(axis=0)
            residuals.append(q[sel] - np.array(q_ref))
            # The mean of n noisy samples is within 5 standard errors (and rounding).
            tol = 5 * sigma / math.sqrt(n) + 1e-9
            if np.abs(mean - q_ref).max() > tol:
                errors.append(f"movement {m['id']} {side}: rest mean {mean} vs {q_ref} (tol {tol:.2e})")
            if side == "after":
                x = fingertip(mean, l1, l2)[0]
                on_bar = abs(x - bar_x) < 5e-3
                if on_bar != (m["kind"] == "pointing"):
                    errors.append(f"movement {m['id']} ({m['kind']}): rest fingertip x {x:.4f}")
                if abs(x - m["tip_end"][0]) > 5e-3:
                    errors.append(f"movement {m['id']}: fingertip x {x:.4f} vs truth {m['tip_end'][0]:.4f}")
                checked.append({"id": m["id"], "kind": m["kind"], "tip_x": x})
    res = np.concatenate(residuals) if residuals else np.zeros((0, 2))
    noise_deg = math.degrees(float(res.std())) if res.size else float("nan")
    # Several hundred rest samples per joint: the sample std is within 10 % of sigma.
    if sigma > 0 and not abs(noise_deg - truth["noise_deg"]) < 0.1 * truth["noise_deg"]:
        errors.append(f"rest noise {noise_deg:.3f} deg vs {truth['noise_deg']} deg")
    if sigma == 0 and res.size and np.abs(res).max() > 1e-12:
        errors.append("noise-free recording with noisy rests")
    print(json.dumps({
        "messages": len(q),
        "rest_samples": int(res.shape[0]),
        "noise_deg": noise_deg,
        "movements": checked,
        "errors": errors,
    }))
    return 1 if errors else 0


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])))
