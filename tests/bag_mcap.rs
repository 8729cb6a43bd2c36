//! MCAP reading of bags written by the Python `mcap` / `mcap-ros2-support` writers
//! (tests/fixtures, made by tests/reference/bag_make_fixtures.py), damaged and wrong bags,
//! the writer checked by Python readers (tests/reference/bag_check.py), and a mutation test
//! of the scanner.
//!
//! The writer test needs `RIOC_PYTHON` (default `.venv/bin/python`) with mcap,
//! mcap-ros2-support, rosbags and numpy.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::bag::scan::scan;
use rioc::bag::DamageKind;
use rioc::bag::{
    list_topics, read_joint_states, read_messages, read_raw, BagError, BagWriter, Qos,
};
use rioc::msgs::{
    decode, CostWeights, DiagnosticArray, DiagnosticStatus, Duration, Header, JointState,
    JointTrajectory, JointTrajectoryPoint, KeyValue, Time,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn manifest() -> Value {
    let text = std::fs::read_to_string(fixtures().join("fixtures.json")).expect("fixtures.json");
    serde_json::from_str(&text).expect("manifest json")
}

fn tmp_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{}-{name}", std::process::id()))
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The JointStates a correct reader returns for a fixture, per the manifest.
fn expected_states(entry: &Value) -> Vec<(u64, JointState)> {
    let mut out: Vec<(u64, JointState)> = entry["messages"]
        .as_array()
        .expect("messages")
        .iter()
        .map(|m| {
            let stamp = Time {
                sec: m["sec"].as_i64().expect("sec") as i32,
                nanosec: m["nanosec"].as_u64().expect("nanosec") as u32,
            };
            let state = JointState {
                header: Header::new(stamp, "base"),
                name: serde_json::from_value(m["name"].clone()).expect("names"),
                position: floats(&m["position"]),
                velocity: floats(&m["velocity"]),
                effort: vec![],
            };
            (m["log_time"].as_u64().expect("log_time"), state)
        })
        .collect();
    out.sort_by_key(|(t, _)| *t);
    out
}

#[test]
fn good_fixtures_read_exactly() {
    let manifest = manifest();
    for name in [
        "joint_states_zstd.mcap",
        "joint_states_lz4_short_names.mcap",
        "joint_states_unchunked.mcap",
        "folder_bag",
    ] {
        let entry = &manifest[name];
        let path = fixtures().join(name);
        let read = read_joint_states(&path, "/joint_states").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(read.damage, None, "{name}");
        assert!(
            read.undecodable.is_empty(),
            "{name}: {:?}",
            read.undecodable
        );
        assert_eq!(
            read.topic.schema_name,
            entry["schema"].as_str().expect("schema")
        );
        assert_eq!(read.topic.message_encoding, "cdr");
        let expected = expected_states(entry);
        assert_eq!(read.messages.len(), expected.len(), "{name}");
        assert_eq!(read.messages, expected, "{name}");
        assert!(read.messages.windows(2).all(|w| w[0].0 <= w[1].0));

        let topics = list_topics(&path).expect("topics");
        let others = entry["other_topics"].as_object().expect("other_topics");
        assert_eq!(topics.len(), 1 + others.len(), "{name}: {topics:?}");
        for (topic, count) in others {
            let info = topics
                .iter()
                .find(|t| &t.topic == topic)
                .expect("other topic");
            assert_eq!(Some(info.message_count), count.as_u64());
        }
    }
}

#[test]
fn topic_name_without_leading_slash_and_raw_reads() {
    let path = fixtures().join("joint_states_zstd.mcap");
    let typed = read_joint_states(&path, "joint_states").expect("relative name");
    let raw = read_raw(&path, "/joint_states").expect("raw");
    assert_eq!(typed.messages.len(), raw.messages.len());
    for ((t1, msg), (t2, r)) in typed.messages.iter().zip(&raw.messages) {
        assert_eq!((t1, t2), (t2, &r.log_time));
        assert_eq!(&decode::<JointState>(&r.data).expect("decodes"), msg);
    }
    let chatter = read_raw(&path, "/chatter").expect("chatter");
    assert_eq!(chatter.topic.schema_name, "std_msgs/msg/String");
    assert_eq!(chatter.messages.len(), 6);
    let qos = read_raw(
        &fixtures().join("joint_states_unchunked.mcap"),
        "/joint_states",
    )
    .expect("unchunked")
    .topic
    .offered_qos()
    .expect("qos yaml");
    assert_eq!(qos, vec![Qos::sensor_data(10)]);
}

fn assert_prefix_of_source(read: &[(u64, JointState)], source: &str) {
    let full = read_joint_states(&fixtures().join(source), "/joint_states").expect("source");
    assert!(read.len() < full.messages.len());
    assert_eq!(read, &full.messages[..read.len()]);
}

#[test]
fn truncated_bag_keeps_messages_before_the_cut() {
    let entry = &manifest()["truncated.mcap"];
    let read = read_joint_states(&fixtures().join("truncated.mcap"), "/joint_states")
        .expect("readable prefix");
    let damage = read.damage.expect("damage reported");
    assert!(damage.contains("truncated"), "{damage}");
    assert!(damage.contains("of 1729"), "{damage}");
    let python = entry["python_messages_before_error"]
        .as_u64()
        .expect("count") as usize;
    // The partial third chunk is streamed, so at least what Python's reader yields.
    assert!(
        read.messages.len() >= python,
        "{} < {python}",
        read.messages.len()
    );
    assert_prefix_of_source(&read.messages, "joint_states_zstd.mcap");
}

#[test]
fn corrupt_chunk_keeps_only_verified_chunks() {
    let entry = &manifest()["corrupt_chunk.mcap"];
    let read = read_joint_states(&fixtures().join("corrupt_chunk.mcap"), "/joint_states")
        .expect("readable prefix");
    let damage = read.damage.expect("damage reported");
    assert!(damage.contains("corrupt"), "{damage}");
    let python = entry["python_messages_before_error"]
        .as_u64()
        .expect("count") as usize;
    assert_eq!(read.messages.len(), python);
    assert_prefix_of_source(&read.messages, "joint_states_zstd.mcap");
}

#[test]
fn damaged_unchunked_message_is_reported_by_the_data_crc() {
    let mut bytes = std::fs::read(fixtures().join("joint_states_unchunked.mcap")).expect("fixture");
    let keep = |t: &str| t == "/joint_states";
    let good = scan(&bytes, &keep).expect("mcap");
    assert!(good.damage.is_none());
    let payload = &good.messages[5].data;
    let at = bytes
        .windows(payload.len())
        .position(|w| w == &payload[..])
        .expect("message bytes in the file");
    bytes[at + payload.len() - 3] ^= 0x40; // inside the last position value
    let damaged = scan(&bytes, &keep).expect("mcap");
    let d = damaged.damage.expect("reported");
    assert_eq!(d.kind, DamageKind::Corrupt);
    assert!(d.detail.contains("Data section CRC"), "{d}");
}

#[test]
fn wrong_bags_give_clear_errors() {
    let err = read_joint_states(&fixtures().join("wrong_schema.mcap"), "/joint_states")
        .expect_err("wrong schema");
    assert!(
        matches!(&err, BagError::WrongSchema { found, expected, .. }
            if found == "std_msgs/msg/String" && expected == "sensor_msgs/msg/JointState"),
        "{err}"
    );
    let err = read_joint_states(&fixtures().join("wrong_encoding.mcap"), "/joint_states")
        .expect_err("wrong encoding");
    assert!(
        matches!(&err, BagError::WrongEncoding { found, .. } if found == "json"),
        "{err}"
    );
    let err =
        read_joint_states(&fixtures().join("empty.mcap"), "/joint_states").expect_err("empty");
    assert!(matches!(err, BagError::Empty { .. }), "{err}");
    assert!(err.to_string().ends_with("the bag holds no messages"));

    let err = read_joint_states(&fixtures().join("joint_states_zstd.mcap"), "/joint_state")
        .expect_err("typo in topic");
    let text = err.to_string();
    assert!(matches!(err, BagError::TopicNotFound { .. }));
    assert!(
        text.contains("/joint_states (sensor_msgs/msg/JointState, 60 messages)"),
        "{text}"
    );
    assert!(
        text.contains("/chatter (std_msgs/msg/String, 6 messages)"),
        "{text}"
    );

    let err =
        read_joint_states(&fixtures().join("no_such.mcap"), "/joint_states").expect_err("missing");
    assert!(
        matches!(&err, BagError::Io { source, .. }
        if source.kind() == std::io::ErrorKind::NotFound),
        "{err}"
    );

    let text_file = tmp_path("not_mcap.mcap");
    std::fs::write(&text_file, "hello, not a bag\n").expect("write");
    let err = read_joint_states(&text_file, "/joint_states").expect_err("not mcap");
    assert!(matches!(err, BagError::NotMcap { .. }), "{err}");

    // A folder without metadata.yaml names the MCAP files it holds.
    let dir = tmp_path("folder_without_metadata");
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::fs::copy(fixtures().join("empty.mcap"), dir.join("x_0.mcap")).expect("copy");
    let err = read_joint_states(&dir, "/joint_states").expect_err("no metadata");
    assert!(matches!(err, BagError::NoMetadata { .. }), "{err}");
    assert!(err.to_string().contains("x_0.mcap"), "{err}");
    // A metadata.yaml listing a missing file or another storage.
    std::fs::write(
        dir.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths: [a.db3]\n",
    )
    .expect("write");
    let err = read_joint_states(&dir, "/joint_states").expect_err("sqlite");
    assert!(err.to_string().contains("storage 'sqlite3'"), "{err}");
    std::fs::write(
        dir.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: [gone.mcap]\n",
    )
    .expect("write");
    let err = read_joint_states(&dir, "/joint_states").expect_err("missing file");
    assert!(
        err.to_string()
            .contains("listed file 'gone.mcap' does not exist"),
        "{err}"
    );
    let _ = std::fs::remove_file(&text_file);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_truncation_keeps_a_prefix_and_is_reported() {
    let keep_js = |t: &str| t == "/joint_states";
    for (name, count) in [
        ("joint_states_lz4_short_names.mcap", 40),
        ("joint_states_unchunked.mcap", 20),
        ("joint_states_zstd.mcap", 60),
    ] {
        let bytes = std::fs::read(fixtures().join(name)).expect("fixture");
        let full = scan(&bytes, &keep_js).expect("mcap");
        assert!(full.damage.is_none());
        assert_eq!(full.messages.len(), count);
        let mut previous = 0;
        for len in 8..bytes.len() {
            let s = scan(&bytes[..len], &keep_js).expect("magic intact");
            // A cut after the data section (in the summary) loses nothing and is not damage.
            match &s.damage {
                Some(d) => {
                    assert_eq!(d.kind, DamageKind::Truncated, "{name} cut at {len}: {d}");
                    assert_eq!(d.len, len as u64);
                }
                None => assert_eq!(s.messages.len(), count, "{name} cut at {len} not reported"),
            }
            // Prefix property, and cutting later never yields fewer messages.
            let n = s.messages.len();
            assert_eq!(s.messages[..], full.messages[..n], "{name} cut at {len}");
            assert!(n >= previous, "{name} cut at {len}");
            previous = n;
        }
        assert_eq!(previous, count);
    }
}

#[test]
fn random_byte_damage_never_alters_or_silently_drops_chunked_messages() {
    let keep_js = |t: &str| t == "/joint_states";
    let mut rng = StdRng::seed_from_u64(5);
    for (name, chunked) in [
        ("joint_states_zstd.mcap", true),
        ("joint_states_lz4_short_names.mcap", true),
        ("joint_states_unchunked.mcap", false),
    ] {
        let bytes = std::fs::read(fixtures().join(name)).expect("fixture");
        let original = scan(&bytes, &keep_js).expect("mcap").messages;
        let (mut damaged, mut kept) = (0, 0);
        for _ in 0..1500 {
            let mut b = bytes.clone();
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(8..b.len());
                b[i] = rng.random();
            }
            let s = scan(&b, &keep_js).expect("magic intact");
            damaged += usize::from(s.damage.is_some());
            kept += s.messages.len();
            if !chunked {
                continue; // unchunked records carry no CRC: only "no panic" holds
            }
            // In CRC-checked chunks, whatever the damage, what is kept is a subsequence of
            // what was written (never altered bytes) and any loss is reported.
            let mut rest = original.iter();
            for m in &s.messages {
                let found = rest.any(|o| o == m);
                assert!(found, "{name}: altered message kept: {:?}", s.damage);
            }
            let n = s.messages.len();
            assert!(
                n == original.len() || s.damage.is_some(),
                "{name}: {n}, no damage"
            );
        }
        if chunked {
            assert!(
                damaged > 1000,
                "{name}: only {damaged} of 1500 mutations detected"
            );
        }
        assert!(
            kept > 1500 * original.len() / 4,
            "{name}: only {kept} messages kept"
        );
    }
}

fn run_check(bag: &Path, expected: &Path) -> String {
    let python = std::env::var_os("RIOC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/bag_check.py");
    let out = Command::new(&python)
        .arg(script)
        .arg(bag)
        .arg(expected)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {} (set RIOC_PYTHON): {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "bag_check failed\nstdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn written_bags_read_back_in_rust_and_python() {
    let path = tmp_path("written.mcap");
    let mut w = BagWriter::create(&path).expect("create");
    let js = w
        .add_channel_with_qos::<JointState>("/joint_states", Qos::sensor_data(10))
        .expect("ch");
    let cw = w
        .add_channel_with_qos::<CostWeights>("/rioc/cost_weights", Qos::latched(1))
        .expect("ch");
    let tr = w
        .add_channel::<JointTrajectory>("/rioc/reconstruction")
        .expect("ch");
    let da = w
        .add_channel::<DiagnosticArray>("/diagnostics")
        .expect("ch");
    assert_eq!(
        w.add_channel::<JointState>("/joint_states")
            .expect("same")
            .id(),
        js.id()
    );
    assert!(w.add_channel::<CostWeights>("/joint_states").is_err());
    let mut expected = json!({});
    let mut states = Vec::new();
    for i in 0..500u64 {
        let t = 1_700_000_000_000_000_000 + i * 10_000_000;
        let msg = JointState {
            header: Header::new(Time::from_nanos(t as i64).expect("time"), "base"),
            name: vec!["shoulder".into(), "elbow".into()],
            position: vec![(i as f64 * 0.01).sin(), (i as f64 * 0.01).cos()],
            velocity: if i % 2 == 0 { vec![0.1, -0.2] } else { vec![] },
            effort: vec![],
        };
        w.write(js, t, &msg).expect("write");
        states.push((t, msg));
    }
    let weights = CostWeights {
        header: Header::new(
            Time {
                sec: 1_700_000_004,
                nanosec: 0,
            },
            "",
        ),
        segment_id: 3,
        segment_start: Time {
            sec: 1_700_000_001,
            nanosec: 250_000_000,
        },
        segment_end: Time {
            sec: 1_700_000_002,
            nanosec: 0,
        },
        cost_names: vec!["jerk".into(), "torque".into()],
        weights: vec![0.7, 0.3],
        weight_std: vec![0.01, 0.02],
        rmse_deg: f64::NAN,
        status: CostWeights::STATUS_MAX_ITERATIONS,
        reason: "outer iteration budget".into(),
        doc_solves: 41,
        solve_time_s: 1.5,
        method: "rioc".into(),
        singular_values: vec![2.0, 0.5],
        noise_deg: vec![0.3, 0.25],
        within_noise: true,
        fit_ratio: 1.05,
        continues_previous: true,
    };
    let trajectory = JointTrajectory {
        header: Header::new(
            Time {
                sec: 1_700_000_004,
                nanosec: 1,
            },
            "base",
        ),
        joint_names: vec!["shoulder".into(), "elbow".into()],
        points: (0..3)
            .map(|k| JointTrajectoryPoint {
                positions: vec![k as f64, -(k as f64)],
                velocities: vec![0.5; 2],
                accelerations: vec![],
                effort: vec![],
                time_from_start: Duration::from_secs_f64(0.01 * k as f64).expect("duration"),
            })
            .collect(),
    };
    let diagnostics = DiagnosticArray {
        header: Header::new(
            Time {
                sec: 1_700_000_004,
                nanosec: 2,
            },
            "",
        ),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "rioc: pipeline".into(),
            message: "1 segment failed".into(),
            hardware_id: "".into(),
            values: vec![KeyValue::new("queue_length", 0), KeyValue::new("failed", 1)],
        }],
    };
    let t_out = 1_700_000_004_000_000_000;
    w.write(cw, t_out, &weights).expect("write");
    w.write(tr, t_out + 1, &trajectory).expect("write");
    w.write(da, t_out + 2, &diagnostics).expect("write");
    w.finish().expect("finish");

    // Our reader.
    let back = read_joint_states(&path, "/joint_states").expect("read back");
    assert_eq!(back.messages, states);
    assert_eq!(
        back.topic.offered_qos().expect("qos"),
        vec![Qos::sensor_data(10)]
    );
    let cws = read_messages::<CostWeights>(&path, "/rioc/cost_weights").expect("read back");
    assert_eq!(cws.messages.len(), 1);
    assert!(cws.messages[0].1.rmse_deg.is_nan());
    assert_eq!(cws.messages[0].1.cost_names, weights.cost_names);
    let trs = read_messages::<JointTrajectory>(&path, "/rioc/reconstruction").expect("read");
    assert_eq!(trs.messages, vec![(t_out + 1, trajectory.clone())]);

    // Python: mcap + mcap-ros2-support decoder, and rosbags.
    expected["/joint_states"] = json!({
        "type": "sensor_msgs/msg/JointState", "reliability": "best_effort",
        "durability": "volatile",
        "messages": states.iter().map(|(t, m)| json!({"log_time": t, "value": m})).collect::<Vec<_>>(),
    });
    expected["/rioc/cost_weights"] = json!({
        "type": "rioc_msgs/msg/CostWeights", "reliability": "reliable",
        "durability": "transient_local",
        "messages": [{"log_time": t_out, "value": weights}],
    });
    expected["/rioc/reconstruction"] = json!({
        "type": "trajectory_msgs/msg/JointTrajectory", "reliability": "reliable",
        "durability": "volatile",
        "messages": [{"log_time": t_out + 1, "value": trajectory}],
    });
    expected["/diagnostics"] = json!({
        "type": "diagnostic_msgs/msg/DiagnosticArray", "reliability": "reliable",
        "durability": "volatile",
        "messages": [{"log_time": t_out + 2, "value": diagnostics}],
    });
    let expected_path = tmp_path("written_expected.json");
    std::fs::write(&expected_path, expected.to_string()).expect("write expected");
    let out = run_check(&path, &expected_path);
    let summary: Value = serde_json::from_str(out.trim()).expect("summary");
    assert_eq!(summary["mcap_ros2_messages"], json!(503), "{out}");
    assert_eq!(summary["rosbags_messages"], json!(503), "{out}");
    assert_eq!(summary["errors"], json!(0), "{out}");
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(&expected_path);
}
