#!/usr/bin/env python3
"""Writes the small MCAP fixtures of tests/bag_mcap.rs into tests/fixtures/ (committed).

Every bag is written by the Python `mcap` / `mcap-ros2-support` writers (not by our Rust
code), with schema texts typed here as rosbag2 stores them. `fixtures.json` records, per
fixture, what a correct reader must return: topic, schema, and the JointState values in
log-time order (floats rounded to 6 decimals so that they print exactly).

  python tests/reference/bag_make_fixtures.py [OUT_DIR]   (default: tests/fixtures)

The output is deterministic: rerunning it rewrites identical files.
"""

from __future__ import annotations

import io
import json
import math
import sys
from pathlib import Path

from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.writer import Writer as Ros2Writer

SEP = "=" * 80
TIME = "int32 sec\nuint32 nanosec\n"
# Long names (Jazzy): dependencies as pkg/msg/Type.
JOINT_STATE_LONG = (
    "# This is a message that holds data to describe the state of a set of torque controlled joints.\n"
    "std_msgs/Header header\n\nstring[] name\n\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n"
    f"{SEP}\nMSG: std_msgs/msg/Header\n# Standard metadata for higher-level stamped data types.\n"
    "builtin_interfaces/Time stamp\n\n# Transform frame with which this data is associated.\n"
    "string frame_id\n"
    f"{SEP}\nMSG: builtin_interfaces/msg/Time\n# This message communicates ROS Time.\n{TIME}"
)
# Short names (Humble and older): dependencies as pkg/Type.
JOINT_STATE_SHORT = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n"
    f"{SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    f"{SEP}\nMSG: builtin_interfaces/Time\n{TIME}"
)
STRING = "string data\n"
QOS = (
    "- history: keep_last\n  depth: 10\n  reliability: best_effort\n  durability: volatile\n"
    "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n"
    "    nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n"
    "    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false"
)
T0 = 1_700_000_000_000_000_000  # ns


def joint_states(n, start=0, names=("shoulder", "elbow"), with_velocity=True):
    """n JointState dicts at 100 Hz: [(log_time_ns, message dict)]."""
    out = []
    for i in range(start, start + n):
        t_ns = T0 + i * 10_000_000
        pos = [round(0.3 + 0.5 * math.sin(0.07 * i + k), 6) for k in range(len(names))]
        vel = [round(0.035 * math.cos(0.07 * i + k), 6) for k in range(len(names))]
        msg = {
            "header": {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9},
                       "frame_id": "base"},
            "name": list(names), "position": pos,
            "velocity": vel if with_velocity and i % 5 else [],  # some without velocity
            "effort": [],
        }
        out.append((t_ns, msg))
    return out


def expected(items):
    return [{"log_time": t, "sec": m["header"]["stamp"]["sec"],
             "nanosec": m["header"]["stamp"]["nanosec"], "name": m["name"],
             "position": m["position"], "velocity": m["velocity"]} for t, m in items]


def write_ros2(path, schema_name, schema_text, items, compression, chunk_size=1024,
               extra_topic=True, order=None):
    with open(path, "wb") as f:
        w = Ros2Writer(f, chunk_size=chunk_size, compression=compression)
        schema = w.register_msgdef(schema_name, schema_text)
        string = w.register_msgdef("std_msgs/msg/String", STRING)
        for seq, idx in enumerate(order if order is not None else range(len(items))):
            t, m = items[idx]
            w.write_message("/joint_states", schema, m, log_time=t, publish_time=t, sequence=seq)
            if extra_topic and idx % 10 == 0:
                w.write_message("/chatter", string, {"data": f"tick {idx}"}, log_time=t + 1,
                                publish_time=t + 1, sequence=seq)
        w.finish()


def write_plain(path, topic, schema_name, schema_encoding, schema_text, message_encoding,
                items, encoder, chunked=True, metadata=None):
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=1024, compression=CompressionType.ZSTD,
                       use_chunking=chunked, enable_data_crcs=True)
        w.start(profile="ros2", library="bag_make_fixtures")
        sid = w.register_schema(schema_name, schema_encoding, schema_text.encode())
        cid = w.register_channel(topic, message_encoding, sid, metadata or {})
        for seq, (t, m) in enumerate(items):
            w.add_message(cid, t, encoder(m), t, seq)
        w.finish()


def python_count_before_error(data, topic="/joint_states"):
    """Messages on `topic` the Python stream reader (CRCs checked) yields before it fails."""
    n, topics = 0, {}
    try:
        for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            if isinstance(record, Message) and topics.get(record.channel_id) == topic:
                n += 1
    except Exception as exc:  # noqa: BLE001 - any failure ends the readable prefix
        return n, type(exc).__name__
    return n, None


def chunk_offsets(data):
    """Byte offsets of the Chunk records (opcode 0x06) of an MCAP buffer."""
    offs, pos = [], 8
    while pos + 9 <= len(data):
        op = data[pos]
        length = int.from_bytes(data[pos + 1:pos + 9], "little")
        if op == 0x06:
            offs.append((pos, length))
        if op == 0x0F:  # DataEnd
            break
        pos += 9 + length
    return offs


def main(out_dir):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {}
    js_encode = serialize_dynamic("sensor_msgs/msg/JointState", JOINT_STATE_LONG)[
        "sensor_msgs/msg/JointState"]

    # 1. Jazzy-style names, zstd chunks, a second topic.
    items = joint_states(60)
    write_ros2(out / "joint_states_zstd.mcap", "sensor_msgs/msg/JointState", JOINT_STATE_LONG,
               items, CompressionType.ZSTD)
    manifest["joint_states_zstd.mcap"] = {
        "topic": "/joint_states", "schema": "sensor_msgs/msg/JointState",
        "messages": expected(items), "other_topics": {"/chatter": 6}}

    # 2. Humble-style names, lz4 chunks, extra joint and reversed order, log times written
    #    out of order (pairs swapped) so the reader must sort.
    items = joint_states(40, names=("elbow", "wrist", "shoulder"))
    order = [i ^ 1 for i in range(40)]
    write_ros2(out / "joint_states_lz4_short_names.mcap", "sensor_msgs/JointState",
               JOINT_STATE_SHORT, items, CompressionType.LZ4, order=order)
    manifest["joint_states_lz4_short_names.mcap"] = {
        "topic": "/joint_states", "schema": "sensor_msgs/JointState",
        "messages": expected(items), "other_topics": {"/chatter": 4}}

    # 3. Unchunked, uncompressed (data section CRC only), with rosbag2 QoS metadata.
    items = joint_states(20, with_velocity=False)
    write_plain(out / "joint_states_unchunked.mcap", "/joint_states",
                "sensor_msgs/msg/JointState", "ros2msg", JOINT_STATE_LONG, "cdr", items,
                js_encode, chunked=False, metadata={"offered_qos_profiles": QOS})
    manifest["joint_states_unchunked.mcap"] = {
        "topic": "/joint_states", "schema": "sensor_msgs/msg/JointState",
        "messages": expected(items), "other_topics": {}, "qos": "best_effort"}

    # 4. Truncated: the zstd bag cut in the middle of its third chunk.
    full = (out / "joint_states_zstd.mcap").read_bytes()
    chunks = chunk_offsets(full)
    start, length = chunks[2]
    cut = start + 9 + length // 2
    (out / "truncated.mcap").write_bytes(full[:cut])
    n, err = python_count_before_error(full[:cut])
    manifest["truncated.mcap"] = {
        "topic": "/joint_states", "source": "joint_states_zstd.mcap", "cut_at": cut,
        "python_messages_before_error": n, "python_error": err}

    # 5. Corrupt: one byte of the second chunk's compressed records flipped.
    data = bytearray(full)
    start, length = chunks[1]
    data[start + 9 + length - 20] ^= 0xFF
    (out / "corrupt_chunk.mcap").write_bytes(bytes(data))
    n, err = python_count_before_error(bytes(data))
    manifest["corrupt_chunk.mcap"] = {
        "topic": "/joint_states", "source": "joint_states_zstd.mcap",
        "python_messages_before_error": n, "python_error": err}

    # 6. Wrong schema on /joint_states.
    write_ros2(out / "wrong_schema.mcap", "std_msgs/msg/String", STRING,
               [(T0 + i, {"data": "x"}) for i in range(3)], CompressionType.ZSTD,
               extra_topic=False)
    manifest["wrong_schema.mcap"] = {"topic": "/joint_states", "schema": "std_msgs/msg/String"}

    # 7. Wrong message encoding (JSON payloads) with a JointState schema.
    write_plain(out / "wrong_encoding.mcap", "/joint_states", "sensor_msgs/msg/JointState",
                "ros2msg", JOINT_STATE_LONG, "json", joint_states(3),
                lambda m: json.dumps(m).encode())
    manifest["wrong_encoding.mcap"] = {"topic": "/joint_states", "encoding": "json"}

    # 8. Empty: schema and channel, no message.
    write_plain(out / "empty.mcap", "/joint_states", "sensor_msgs/msg/JointState", "ros2msg",
                JOINT_STATE_LONG, "cdr", [], js_encode)
    manifest["empty.mcap"] = {"topic": "/joint_states"}

    # 9. A rosbag2 folder of two files and its metadata.yaml.
    folder = out / "folder_bag"
    folder.mkdir(exist_ok=True)
    first, second = joint_states(15), joint_states(15, start=15)
    for name, part in (("folder_bag_0.mcap", first), ("folder_bag_1.mcap", second)):
        write_ros2(folder / name, "sensor_msgs/msg/JointState", JOINT_STATE_LONG, part,
                   CompressionType.ZSTD, extra_topic=False)
    duration = second[-1][0] - first[0][0]
    (folder / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        f"  duration:\n    nanoseconds: {duration}\n"
        f"  starting_time:\n    nanoseconds_since_epoch: {first[0][0]}\n"
        "  message_count: 30\n  topics_with_message_count:\n    - topic_metadata:\n"
        "        name: /joint_states\n        type: sensor_msgs/msg/JointState\n"
        "        serialization_format: cdr\n        offered_qos_profiles: []\n"
        "        type_description_hash: \"\"\n      message_count: 30\n"
        "  compression_format: \"\"\n  compression_mode: \"\"\n"
        "  relative_file_paths:\n    - folder_bag_0.mcap\n    - folder_bag_1.mcap\n"
        "  files:\n"
        f"    - path: folder_bag_0.mcap\n      starting_time:\n        nanoseconds_since_epoch: {first[0][0]}\n"
        "      duration:\n        nanoseconds: 140000000\n      message_count: 15\n"
        f"    - path: folder_bag_1.mcap\n      starting_time:\n        nanoseconds_since_epoch: {second[0][0]}\n"
        "      duration:\n        nanoseconds: 140000000\n      message_count: 15\n"
        "  custom_data: ~\n  ros_distro: jazzy\n")
    manifest["folder_bag"] = {"topic": "/joint_states", "schema": "sensor_msgs/msg/JointState",
                              "messages": expected(first + second), "other_topics": {}}

    (out / "fixtures.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    sizes = {p.name: p.stat().st_size for p in sorted(out.rglob("*.mcap"))}
    print(json.dumps(sizes))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "fixtures")
