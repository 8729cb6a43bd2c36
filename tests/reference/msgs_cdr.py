#!/usr/bin/env python3
"""Independent CDR reference for the rioc message mirrors (used by tests/msgs_cdr.rs).

Two independent implementations check the Rust bytes: `rosbags` (its own ROS 2 Jazzy type
definitions for the standard messages, CostWeights registered from the committed .msg file)
and `mcap-ros2-support` (decoding and encoding with the schema text the Rust side generates).

  msgs_cdr.py check CASES.json   Rust-made cases {type, schema, cdr_hex, value}: decode the
                                 bytes with both libraries and compare to `value`; encode
                                 `value` with both and compare to the bytes; parse each part of
                                 the schema text and compare it to rosbags' own definition.
  msgs_cdr.py make OUT.json      Python-made cases {type, cdr_hex, value} (seeded random
                                 messages serialized by rosbags) for Rust to decode.

Floats in JSON: NaN is `null` (serde_json writes NaN as null). Exit status 1 on a mismatch,
with every mismatch printed.
"""

from __future__ import annotations

import json
import math
import random
import re
import sys
from pathlib import Path

import numpy as np
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[2]
COST_WEIGHTS_MSG = REPO / "msg" / "rioc_msgs" / "msg" / "CostWeights.msg"
SUBJECT_WEIGHTS_MSG = REPO / "msg" / "rioc_msgs" / "msg" / "SubjectWeights.msg"
FLOAT_TYPES = {"float32", "float64"}
INT_TYPES = {"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32",
             "int64", "uint64"}


def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(COST_WEIGHTS_MSG.read_text(), "rioc_msgs/msg/CostWeights"))
    store.register(get_types_from_msg(SUBJECT_WEIGHTS_MSG.read_text(),
                                      "rioc_msgs/msg/SubjectWeights"))
    return store


def plain(store, typename, obj):
    """Message object (rosbags or mcap_ros2) -> JSON-like value, fields as rosbags defines."""
    return {name: _plain(store, desc, getattr(obj, name))
            for name, desc in store.fielddefs[typename][1]}


def _plain(store, desc, value):
    kind, spec = desc
    if kind == Nodetype.NAME:
        return plain(store, spec, value)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, (bytes, bytearray)):
            value = list(value)
        return [_plain(store, spec[0], v) for v in value]
    if isinstance(value, (float, np.floating)):
        return None if math.isnan(value) else float(value)
    if isinstance(value, (bytes, bytearray)) and len(value) == 1:
        return value[0]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return value


def revive_floats(store, typename, value):
    """JSON value -> same with null restored to NaN in float fields (guided by rosbags defs)."""
    out = {}
    for name, desc in store.fielddefs[typename][1]:
        out[name] = _revive(store, desc, value[name])
    return out


def _revive(store, desc, value):
    kind, spec = desc
    if kind == Nodetype.BASE:
        return math.nan if value is None and spec[0] in FLOAT_TYPES else value
    if kind == Nodetype.NAME:
        return revive_floats(store, spec, value)
    return [_revive(store, spec[0], v) for v in value]


def build(store, typename, value):
    """JSON value (floats already revived) -> rosbags message object."""
    cls = store.types[typename]
    kwargs = {}
    for name, desc in store.fielddefs[typename][1]:
        kind, spec = desc
        v = value[name]
        if kind == Nodetype.BASE:
            kwargs[name] = v
        elif kind == Nodetype.NAME:
            kwargs[name] = build(store, spec, v)
        else:
            (sub_kind, sub_spec), _ = spec
            if sub_kind == Nodetype.BASE and sub_spec[0] in FLOAT_TYPES:
                kwargs[name] = np.array(v, dtype=np.float64 if sub_spec[0] == "float64" else np.float32)
            elif sub_kind == Nodetype.BASE and sub_spec[0] in INT_TYPES:
                kwargs[name] = np.array(v, dtype=np.dtype(sub_spec[0].replace("byte", "uint8")))
            elif sub_kind == Nodetype.BASE:
                kwargs[name] = list(v)
            else:
                kwargs[name] = [build(store, sub_spec, x) for x in v]
    return cls(**kwargs)


def split_schema(schema_name, text):
    """rosbag2 concatenated schema -> [(type name, definition text)]."""
    parts = re.split(r"^={3,}\s*$", text, flags=re.MULTILINE)
    out = [(schema_name, parts[0])]
    for part in parts[1:]:
        m = re.match(r"\s*MSG:\s+(\S+)\s*\n", part)
        if not m:
            raise ValueError(f"schema part without 'MSG:' line: {part[:60]!r}")
        out.append((m.group(1), part[m.end():]))
    return out


def normalize_type(name):
    pkg, *_, ty = name.split("/")
    return f"{pkg}/msg/{ty}"


def check(cases_path):
    store = typestore()
    cases = json.loads(Path(cases_path).read_text())["cases"]
    errors = []
    checked = 0
    for i, case in enumerate(cases):
        typename, raw, expected = case["type"], bytes.fromhex(case["cdr_hex"]), case["value"]
        label = f"case {i} ({typename})"
        # 1. rosbags decodes with its own definitions.
        got = plain(store, typename, store.deserialize_cdr(raw, typename))
        if got != expected:
            errors.append(f"{label}: rosbags decoded {got} != {expected}")
        # 2. mcap-ros2-support decodes with the Rust schema text.
        decoders = generate_dynamic(typename, case["schema"])
        got = plain(store, typename, decoders[typename](raw))
        if got != expected:
            errors.append(f"{label}: mcap_ros2 decoded {got} != {expected}")
        # 3. both encoders reproduce the Rust bytes from the value.
        value = revive_floats(store, typename, expected)
        ours = bytes(store.serialize_cdr(build(store, typename, value), typename, little_endian=True))
        if ours != raw:
            errors.append(f"{label}: rosbags encoded {ours.hex()} != rust {raw.hex()}")
        theirs = serialize_dynamic(typename, case["schema"])[typename](value)
        if bytes(theirs) != raw:
            errors.append(f"{label}: mcap_ros2 encoded {bytes(theirs).hex()} != rust {raw.hex()}")
        # 4. every part of the schema text is the type rosbags knows.
        for part_name, part_text in split_schema(typename, case["schema"]):
            full = normalize_type(part_name)
            parsed = get_types_from_msg(part_text, full)[full]
            if list(parsed[1]) != list(store.fielddefs[full][1]):
                errors.append(f"{label}: schema part {part_name} fields {parsed[1]} "
                              f"!= {store.fielddefs[full][1]}")
            if [tuple(c) for c in parsed[0]] != [tuple(c) for c in store.fielddefs[full][0]]:
                errors.append(f"{label}: schema part {part_name} constants differ")
        checked += 1
    for e in errors:
        print(e, file=sys.stderr)
    print(json.dumps({"checked": checked, "errors": len(errors)}))
    return 1 if errors else 0


def rnd_float(rng):
    return round(rng.uniform(-1e3, 1e3), 6)


def rnd_str(rng):
    alphabet = ["a", "b", "_", "z", "0", "ü", "肘", " "]
    return "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 9)))


def rnd_time(rng):
    return {"sec": rng.randint(-2**31, 2**31 - 1), "nanosec": rng.randint(0, 999_999_999)}


def rnd_header(rng):
    return {"stamp": rnd_time(rng), "frame_id": rnd_str(rng)}


def rnd_floats(rng, n=None):
    return [rnd_float(rng) for _ in range(rng.randint(0, 5) if n is None else n)]


def make_value(rng, typename):
    n = rng.randint(0, 4)
    if typename == "sensor_msgs/msg/JointState":
        return {"header": rnd_header(rng), "name": [rnd_str(rng) for _ in range(n)],
                "position": rnd_floats(rng, n), "velocity": rnd_floats(rng),
                "effort": rnd_floats(rng)}
    if typename == "trajectory_msgs/msg/JointTrajectory":
        return {"header": rnd_header(rng), "joint_names": [rnd_str(rng) for _ in range(n)],
                "points": [{"positions": rnd_floats(rng), "velocities": rnd_floats(rng),
                            "accelerations": rnd_floats(rng), "effort": rnd_floats(rng),
                            "time_from_start": rnd_time(rng)} for _ in range(rng.randint(0, 3))]}
    if typename == "diagnostic_msgs/msg/DiagnosticArray":
        return {"header": rnd_header(rng),
                "status": [{"level": rng.randint(0, 3), "name": rnd_str(rng),
                            "message": rnd_str(rng), "hardware_id": rnd_str(rng),
                            "values": [{"key": rnd_str(rng), "value": rnd_str(rng)}
                                       for _ in range(rng.randint(0, 3))]}
                           for _ in range(n)]}
    if typename == "rioc_msgs/msg/CostWeights":
        return {"header": rnd_header(rng), "segment_id": rng.randint(0, 2**32 - 1),
                "segment_start": rnd_time(rng), "segment_end": rnd_time(rng),
                "cost_names": [rnd_str(rng) for _ in range(n)], "weights": rnd_floats(rng, n),
                "weight_std": rnd_floats(rng, n), "rmse_deg": rnd_float(rng),
                "status": rng.randint(0, 5), "reason": rnd_str(rng),
                "doc_solves": rng.randint(0, 2**32 - 1), "solve_time_s": rnd_float(rng),
                "method": rng.choice(["rioc", "bilevel"]), "singular_values": rnd_floats(rng),
                "noise_deg": rnd_floats(rng), "within_noise": rng.random() < 0.5,
                "fit_ratio": rnd_float(rng), "continues_previous": rng.random() < 0.5}
    if typename == "rioc_msgs/msg/SubjectWeights":
        excluded = rng.randint(0, 3)
        return {"header": rnd_header(rng), "estimate_id": rng.randint(0, 2**32 - 1),
                "movements_used": rng.randint(0, 20),
                "used_segment_ids": [rng.randint(0, 2**32 - 1) for _ in range(n)],
                "excluded_segment_ids": [rng.randint(0, 2**32 - 1) for _ in range(excluded)],
                "excluded_reasons": [rnd_str(rng) for _ in range(excluded)],
                "cost_names": [rnd_str(rng) for _ in range(n)], "weights": rnd_floats(rng, n),
                "weight_std": rnd_floats(rng, n), "covariance": rnd_floats(rng, n * n),
                "singular_values": rnd_floats(rng), "condition": rnd_float(rng),
                "last_segment_id": rng.randint(0, 2**32 - 1),
                "last_consistency_statistic": rnd_float(rng),
                "last_consistency_p_value": rnd_float(rng),
                "last_consistent": rng.random() < 0.5}
    if typename == "std_msgs/msg/Header":
        return rnd_header(rng)
    raise ValueError(typename)


MAKE_TYPES = ["sensor_msgs/msg/JointState", "trajectory_msgs/msg/JointTrajectory",
              "diagnostic_msgs/msg/DiagnosticArray", "rioc_msgs/msg/CostWeights",
              "rioc_msgs/msg/SubjectWeights", "std_msgs/msg/Header"]


def make(out_path):
    store = typestore()
    rng = random.Random(20240611)
    cases = []
    for typename in MAKE_TYPES:
        for _ in range(8):
            value = make_value(rng, typename)
            raw = bytes(store.serialize_cdr(build(store, typename, value), typename,
                                            little_endian=True))
            cases.append({"type": typename, "cdr_hex": raw.hex(), "value": value})
    Path(out_path).write_text(json.dumps({"cases": cases}, ensure_ascii=False))
    print(json.dumps({"made": len(cases)}))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in {"check", "make"}:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(check(sys.argv[2]) if sys.argv[1] == "check" else make(sys.argv[2]))
