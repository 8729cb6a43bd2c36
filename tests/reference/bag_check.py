#!/usr/bin/env python3
"""Checks an MCAP written by rioc's BagWriter with independent readers (tests/bag_mcap.rs).

  bag_check.py BAG.mcap EXPECTED.json

EXPECTED maps topic -> {type, reliability, durability, messages: [{log_time, value}]} with
values as serde_json writes them (NaN is null). Checked:
- `mcap`: header profile `ros2`, statistics, per channel `cdr` encoding, a `ros2msg` schema
  named as the type, `offered_qos_profiles` YAML with the expected policies;
- `mcap-ros2-support`: every message decodes (with the stored schema text) to the value;
- `rosbags`: the bag, opened as a rosbag2 folder (metadata.yaml made here as `ros2 bag
  reindex` would), decodes every message with type definitions parsed from the stored
  schemas only (no built-in types) to the same value.
Prints {"mcap_ros2_messages": n, "rosbags_messages": n, "errors": k}; exit 1 on any error.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from ruamel.yaml import YAML
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

sys.path.insert(0, str(Path(__file__).resolve().parent))
from msgs_cdr import normalize_type, plain, split_schema  # noqa: E402


def store_from_schemas(schemas):
    """A rosbags typestore holding only the types defined by the bag's schema texts."""
    store = get_typestore(Stores.EMPTY)
    types = {}
    for name, text in schemas:
        for part_name, part_text in split_schema(name, text):
            types.update(get_types_from_msg(part_text, normalize_type(part_name)))
    store.register(types)
    return store


def main(bag_path, expected_path):
    bag = Path(bag_path)
    expected = json.loads(Path(expected_path).read_text())
    errors = []
    total_expected = sum(len(v["messages"]) for v in expected.values())

    with bag.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        if header.profile != "ros2":
            errors.append(f"profile {header.profile!r} != 'ros2'")
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            errors.append("no summary statistics")
        elif summary.statistics.message_count != total_expected:
            errors.append(f"statistics count {summary.statistics.message_count} != {total_expected}")
        schemas = []
        qos_by_topic = {}
        for ch in summary.channels.values() if summary else []:
            want = expected.get(ch.topic)
            if want is None:
                errors.append(f"unexpected channel {ch.topic}")
                continue
            schema = summary.schemas.get(ch.schema_id)
            if ch.message_encoding != "cdr":
                errors.append(f"{ch.topic}: encoding {ch.message_encoding}")
            if schema is None or schema.encoding != "ros2msg" or schema.name != want["type"]:
                errors.append(f"{ch.topic}: schema {schema and (schema.name, schema.encoding)}")
            else:
                schemas.append((schema.name, schema.data.decode()))
            qos = YAML(typ="safe").load(ch.metadata.get("offered_qos_profiles", ""))
            qos_by_topic[ch.topic] = qos
            if not (isinstance(qos, list) and len(qos) == 1
                    and qos[0].get("reliability") == want["reliability"]
                    and qos[0].get("durability") == want["durability"]):
                errors.append(f"{ch.topic}: offered_qos_profiles {qos!r}")
    store = store_from_schemas(schemas)

    def compare(source, topic, typename, i, log_time, obj):
        msgs = expected[topic]["messages"]
        if i >= len(msgs):
            errors.append(f"{source}: extra message on {topic}")
            return
        want = msgs[i]
        got = plain(store, typename, obj)
        if log_time != want["log_time"] or got != want["value"]:
            errors.append(f"{source}: {topic}[{i}] at {log_time}: {got} != {want}")

    counts = {}
    n_mcap = 0
    with bag.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            i = counts.get(channel.topic, 0)
            counts[channel.topic] = i + 1
            compare("mcap_ros2", channel.topic, schema.name, i, message.log_time, decoded)
            n_mcap += 1

    n_rosbags = 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "bag"
        folder.mkdir()
        (folder / bag.name).symlink_to(bag.resolve())
        times = [m["log_time"] for v in expected.values() for m in v["messages"]]
        metadata = {"rosbag2_bagfile_information": {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": max(times) - min(times) + 1},
            "starting_time": {"nanoseconds_since_epoch": min(times)},
            "message_count": total_expected,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t, "type": v["type"], "serialization_format": "cdr",
                                    # as recorded in the channel: rosbags matches on it
                                    "offered_qos_profiles": qos_by_topic.get(t, []),
                                    "type_description_hash": ""},
                 "message_count": len(v["messages"])}
                for t, v in expected.items()],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [bag.name], "files": []}}
        with (folder / "metadata.yaml").open("w") as out:
            YAML(typ="safe").dump(metadata, out)
        counts = {}
        with AnyReader([folder]) as reader:
            for conn in reader.connections:
                if conn.msgdef.format.name != "MSG":
                    errors.append(f"rosbags: {conn.topic} has no ros2msg definition")
            for conn, log_time, raw in reader.messages():
                i = counts.get(conn.topic, 0)
                counts[conn.topic] = i + 1
                compare("rosbags", conn.topic, conn.msgtype, i, log_time,
                        reader.deserialize(raw, conn.msgtype))
                n_rosbags += 1

    for e in errors[:20]:
        print(e, file=sys.stderr)
    print(json.dumps({"mcap_ros2_messages": n_mcap, "rosbags_messages": n_rosbags,
                      "errors": len(errors)}))
    return 1 if errors else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
