#!/usr/bin/env python3
"""Checks a rosbag2 folder written by rioc (tests/bag_rosbag2.rs) with independent tools.

  bag_rosbag2_check.py BAG_FOLDER EXPECTED.json MSG_DIR

EXPECTED maps topic -> {type, count}. MSG_DIR is the rioc_msgs package's msg/ folder.
Checked:
- metadata.yaml: version 9, storage mcap, per topic the type, `cdr`, the message count and
  the `type_description_hash`, which must equal the REP-2011 hash computed here by ROS 2's
  own generator: for standard types the hash published in the Jazzy packages
  (share/<pkg>/msg/<Type>.json); for rioc_msgs types, rosidl_adapter (.msg -> .idl),
  rosidl_parser and rosidl_generator_type_description on the .msg file of MSG_DIR;
- `rosbags` opens the folder as a rosbag2 bag (its own metadata.yaml, nothing made here),
  finds every topic with its count, and decodes every message with type definitions parsed
  from the stored schemas only;
- the MCAP channels carry the same hash in `topic_type_hash`.
Prints {"topics": n, "rosbags_messages": n, "errors": k}; exit 1 on any error.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

sys.path.insert(0, str(Path(__file__).resolve().parent))
from msgs_cdr import normalize_type, split_schema  # noqa: E402


def published(type_name):
    """type name -> {type_hashes, type_map} from a Jazzy package's generated JSON."""
    pkg, _, name = type_name.split("/")
    path = Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text())


def rioc_msgs_hash(type_name, msg_dir):
    """The hash ROS 2's generator computes for a rioc_msgs .msg file."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import (
        calculate_type_hash, extract_full_type_description,
        serialize_individual_type_description)
    from rosidl_parser.definition import IdlLocator, Message
    from rosidl_parser.parser import parse_idl_file

    pkg, _, name = type_name.split("/")
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
        pkg_dir = Path(msg_dir).resolve().parent
        convert_msg_to_idl(pkg_dir, pkg, Path("msg") / f"{name}.msg", Path(tmp))
        idl = parse_idl_file(IdlLocator(Path(tmp), f"{name}.idl"))
    msg = idl.content.get_elements_of_type(Message)[0]
    own = serialize_individual_type_description(
        msg.structure.namespaced_type, msg.structure.members)
    type_map = {type_name: own}
    pending = [f["type"]["nested_type_name"] for f in own["fields"]]
    while pending:
        dep = pending.pop()
        if not dep or dep in type_map:
            continue
        info = published(dep)
        if info is None:
            raise SystemExit(f"no published description of {dep}")
        desc = info["type_description_msg"]
        for d in [desc["type_description"], *desc["referenced_type_descriptions"]]:
            type_map.setdefault(d["type_name"], d)
    return calculate_type_hash(extract_full_type_description(type_name, type_map))


def reference_hash(type_name, msg_dir):
    if type_name.startswith("rioc_msgs/"):
        return rioc_msgs_hash(type_name, msg_dir)
    info = published(type_name)
    if info is None:
        return None
    return info["type_hashes"][0]["hash_string"]


def main(folder, expected_path, msg_dir):
    folder = Path(folder)
    expected = json.loads(Path(expected_path).read_text())
    errors = []
    meta = YAML(typ="safe").load((folder / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    if info.get("version") != 9 or info.get("storage_identifier") != "mcap":
        errors.append(f"version/storage {info.get('version')}/{info.get('storage_identifier')}")
    hashes = {}
    listed = {}
    for t in info.get("topics_with_message_count", []):
        tm = t["topic_metadata"]
        listed[tm["name"]] = t["message_count"]
        want = expected.get(tm["name"])
        if want is None:
            errors.append(f"unexpected topic {tm['name']}")
            continue
        if tm["type"] != want["type"] or tm["serialization_format"] != "cdr":
            errors.append(f"{tm['name']}: {tm['type']} / {tm['serialization_format']}")
        if t["message_count"] != want["count"]:
            errors.append(f"{tm['name']}: count {t['message_count']} != {want['count']}")
        ref = reference_hash(tm["type"], msg_dir)
        hashes[tm["name"]] = tm["type_description_hash"]
        if ref is None or tm["type_description_hash"] != ref:
            errors.append(f"{tm['name']}: hash {tm['type_description_hash']} != {ref}")
        if not isinstance(tm["offered_qos_profiles"], list):
            errors.append(f"{tm['name']}: offered_qos_profiles is not a list (version 9)")
    if set(listed) != set(expected):
        errors.append(f"topics {sorted(listed)} != {sorted(expected)}")
    if info.get("message_count") != sum(v["count"] for v in expected.values()):
        errors.append(f"message_count {info.get('message_count')}")

    for rel in info.get("relative_file_paths", []):
        with (folder / rel).open("rb") as f:
            summary = make_reader(f).get_summary()
        for ch in summary.channels.values():
            if ch.metadata.get("topic_type_hash") != hashes.get(ch.topic):
                errors.append(f"{ch.topic}: channel topic_type_hash "
                              f"{ch.metadata.get('topic_type_hash')}")

    n = 0
    counts = {}
    with AnyReader([folder]) as reader:
        store = get_typestore(Stores.EMPTY)
        types = {}
        for conn in reader.connections:
            for part_name, part_text in split_schema(conn.msgtype, conn.msgdef.data):
                types.update(get_types_from_msg(part_text, normalize_type(part_name)))
        store.register(types)
        for conn, _, raw in reader.messages():
            store.deserialize_cdr(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            n += 1
    for topic, want in expected.items():
        if counts.get(topic, 0) != want["count"]:
            errors.append(f"rosbags: {topic} {counts.get(topic, 0)} != {want['count']}")

    for e in errors[:20]:
        print(e, file=sys.stderr)
    print(json.dumps({"topics": len(listed), "rosbags_messages": n, "errors": len(errors)}))
    return 1 if errors else 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))
