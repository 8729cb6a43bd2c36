//! `rioc play` of a rosbag2 folder recorded by `rioc replay --record`: every topic of a known
//! type reaches an rclpy subscriber (tests/reference/bag_play_check.py), run inside a
//! loopback-only network namespace (launch-scripts/netns-run).
//!
//! Needs `RIOC_PYTHON` with rclpy, and rioc_msgs for rclpy: `RIOC_ROS_ENV`, else
//! build/ros/env.sh (built by tests/ros/build_msgs.sh when missing).

use rioc::bag::{list_topics, BagWriter};
use rioc::msgs::{Header, JointState, RosMessage, Time};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
    std::env::var_os("RIOC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv/bin/python"))
}

/// build/ros/env.sh (or `RIOC_ROS_ENV`), building rioc_msgs first if needed.
fn ros_env() -> PathBuf {
    if let Some(env) = std::env::var_os("RIOC_ROS_ENV") {
        return PathBuf::from(env);
    }
    let env = repo().join("build/ros/env.sh");
    if !env.exists() {
        let out = Command::new(repo().join("tests/ros/build_msgs.sh"))
            .env("RIOC_PYTHON", python())
            .output()
            .expect("running tests/ros/build_msgs.sh");
        assert!(
            out.status.success(),
            "build_msgs.sh failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    env
}

/// A message type rioc does not know, to be listed as skipped.
#[derive(serde::Serialize, serde::Deserialize)]
struct Unknown {
    data: String,
}

impl RosMessage for Unknown {
    const TYPE_NAME: &'static str = "std_msgs/msg/String";
    const MSG_TEXT: &'static str = "string data\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
}

#[test]
fn play_publishes_every_known_topic_and_skips_the_others() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{}-play", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let folder = dir.join("rec");
    let out = Command::new(env!("CARGO_BIN_EXE_rioc"))
        .args(["replay", "bags/pointing.mcap", "--record"])
        .arg(&folder)
        .current_dir(repo())
        .output()
        .expect("replay");
    assert_eq!(out.status.code(), Some(0));
    // A second bag: the recording's joint states plus a topic of an unknown type.
    let mixed = dir.join("mixed");
    let mut w = BagWriter::create_bag(&mixed).expect("bag");
    let js = w.add_channel::<JointState>("/joint_states").expect("ch");
    let other = w.add_channel::<Unknown>("/chatter").expect("ch");
    for i in 0..50u64 {
        let t = 1_000_000_000 + i * 10_000_000;
        let msg = JointState {
            header: Header::new(Time::from_nanos(t as i64).expect("time"), ""),
            name: vec!["shoulder".into(), "elbow".into()],
            position: vec![0.1 * i as f64, 0.0],
            ..Default::default()
        };
        w.write(js, t, &msg).expect("write");
        w.write(other, t, &Unknown { data: "x".into() })
            .expect("write");
    }
    w.finish().expect("finish");

    let topics = list_topics(&folder).expect("topics");
    let mut played = json!({});
    for t in &topics {
        played[&t.topic] = json!({"type": t.schema_name, "count": t.message_count});
    }
    assert!(topics.len() >= 4, "{topics:?}");
    let cases = [
        (folder, json!({"played": played, "skipped": []})),
        (
            mixed,
            json!({"played": {"/joint_states": {"type": JointState::TYPE_NAME, "count": 50}},
                   "skipped": ["/chatter"]}),
        ),
    ];
    for (i, (bag, expected)) in cases.iter().enumerate() {
        let exp = dir.join(format!("expected{i}.json"));
        std::fs::write(&exp, expected.to_string()).expect("expected");
        let script = format!(
            ". '{}' && exec '{}' '{}' --rioc '{}' --bag '{}' --expect '{}' --rate 20",
            ros_env().display(),
            python().display(),
            repo().join("tests/reference/bag_play_check.py").display(),
            env!("CARGO_BIN_EXE_rioc"),
            bag.display(),
            exp.display()
        );
        let out = Command::new(repo().join("launch-scripts/netns-run"))
            .args(["sh", "-c", &script])
            .output()
            .expect("netns-run");
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.success(), "play check {i} failed:\n{text}");
        assert!(text.contains("0 failed"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
