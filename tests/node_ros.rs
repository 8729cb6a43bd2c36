//! Integration with real ROS 2 Jazzy (rclpy from PyPI), each test inside its own network
//! namespace with only loopback (launch-scripts/netns-run).
//!
//! Needs the Python of `RIOC_PYTHON` (default `.venv/bin/python`) with the packages of
//! tests/ros/requirements.txt; rioc_msgs is built for it by tests/ros/build_msgs.sh when
//! build/ros/env.sh is missing.

mod node_support;

use node_support::*;
use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, OnceLock};

fn python() -> PathBuf {
    let p = std::env::var_os("RIOC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv/bin/python"));
    assert!(
        p.exists(),
        "no Python at {} for the rclpy tests: create the venv (.ci/run does) or set RIOC_PYTHON",
        p.display()
    );
    p
}

/// build/ros/env.sh, building rioc_msgs first if needed (once per test binary).
fn ros_env() -> PathBuf {
    static ENV: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    ENV.get_or_init(|| {
        let env = repo().join("build/ros/env.sh");
        if !env.exists() {
            let out = Command::new(repo().join("tests/ros/build_msgs.sh"))
                .env("RIOC_PYTHON", python())
                .output()
                .map_err(|e| format!("running build_msgs.sh: {e}"))?;
            if !out.status.success() {
                return Err(format!(
                    "build_msgs.sh failed:\n{}\n{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
        }
        Ok(env)
    })
    .clone()
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Exit code of the scripts when their publishers never matched the node's subscription.
const EXIT_NO_DISCOVERY: i32 = 3;

/// Runs `python SCRIPT ARGS` inside a fresh network namespace with the ROS environment.
/// Returns whether it exited 0 and what it printed.
///
/// The scenarios run one at a time. Started together (the test harness runs tests in
/// parallel), 3 rclpy processes and 4 nodes start DDS at once on 2 cores, and Fast DDS
/// sometimes never learned a node's endpoints: rclpy listed some of that node's topics but
/// not its subscription. That is how the two-arm scenario failed in CI, twice in a row. With
/// multicast switched on for the loopback (which makes it likelier), it happened in 4 of 34
/// parallel runs here and in 0 of 14 serial ones. A network namespace does not isolate CPU.
///
/// When DDS discovery did not complete (exit 3: rclpy's publisher never matched the node's
/// subscription within 30 s; the script prints what it did discover), the whole scenario
/// runs once more in a new namespace, and both outputs are returned.
fn run_in_netns(script: &str, args: &[String], domain: Option<&str>) -> (bool, String) {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    // A scenario that panicked while holding the lock leaves it poisoned, not unusable.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (code, first) = run_once_in_netns(script, args, domain);
    if code != Some(EXIT_NO_DISCOVERY) {
        return (code == Some(0), first);
    }
    let (code, second) = run_once_in_netns(script, args, domain);
    let text =
        format!("{first}\n==== DDS discovery did not complete; second attempt ====\n{second}");
    (code == Some(0), text)
}

fn run_once_in_netns(script: &str, args: &[String], domain: Option<&str>) -> (Option<i32>, String) {
    let env = ros_env();
    let mut cmdline = format!(
        ". '{}' && exec '{}' '{}'",
        env.display(),
        python().display(),
        repo().join(script).display()
    );
    for a in args {
        cmdline.push_str(&format!(" '{a}'"));
    }
    let mut cmd = Command::new(repo().join("launch-scripts/netns-run"));
    cmd.arg("sh").arg("-c").arg(&cmdline).current_dir(repo());
    match domain {
        Some(d) => cmd.env("ROS_DOMAIN_ID", d),
        None => cmd.env_remove("ROS_DOMAIN_ID"),
    };
    let out = cmd.output().expect("run netns-run");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code(), text)
}

#[test]
fn rclpy_stream_gives_one_cost_weights_per_movement_and_bad_messages_are_survived() {
    // Remapped input topic, domain 7, reliable and best-effort publishers, bad messages.
    let dir = scratch("ros_node");
    let s = session(
        &config(),
        &[[-1.4, 0.2], [-1.5, 0.5], [-1.3, 0.3]],
        1_700_000_000.0,
    );
    let bag_path = dir.join("rec.mcap");
    write_bag(&bag_path, &s);
    let movements: Vec<&str> = s
        .movements
        .iter()
        .map(|m| if m.2 { "1" } else { "0" })
        .collect();
    let (ok, text) = run_in_netns(
        "tests/ros/node_scenario.py",
        &[
            "--rioc".into(),
            env!("CARGO_BIN_EXE_rioc").into(),
            "--bag".into(),
            bag_path.display().to_string(),
            "--movements".into(),
            movements.join(","),
            "--log".into(),
            dir.join("node.log").display().to_string(),
            "--topic".into(),
            "/arm/joint_states".into(),
        ],
        // Both sides on domain 7: the node takes it from ROS_DOMAIN_ID as rclpy does.
        Some("7"),
    );
    println!("{text}");
    assert!(ok, "rclpy scenario failed:\n{text}");
    assert!(text.contains("0 failed"), "{text}");
}

#[test]
fn rioc_play_publishes_a_bag_to_rclpy_at_its_timing_under_a_remapped_name() {
    let dir = scratch("ros_play");
    let s = session(&config(), &[[-1.4, 0.2]], 50.0);
    let bag_path = dir.join("rec.mcap");
    write_bag(&bag_path, &s);
    let duration = s.t[s.t.len() - 1] - s.t[0];
    let (ok, text) = run_in_netns(
        "tests/ros/play_check.py",
        &[
            "--rioc".into(),
            env!("CARGO_BIN_EXE_rioc").into(),
            "--bag".into(),
            bag_path.display().to_string(),
            "--count".into(),
            s.t.len().to_string(),
            "--duration".into(),
            duration.to_string(),
            "--rate".into(),
            "4".into(),
            "--remap".into(),
            "/joint_states:=/arm/joint_states".into(),
        ],
        None,
    );
    println!("{text}");
    assert!(ok, "rioc play check failed:\n{text}");
}

#[test]
fn two_namespaced_nodes_in_one_domain_each_identify_only_their_own_arm() {
    let dir = scratch("ros_two_arms");
    let cfg = config();
    let left = session(&cfg, &[[-1.4, 0.2]], 1_700_000_000.0);
    let right = session(&cfg, &[[-1.5, 0.5], [-1.3, 0.3]], 1_700_000_000.0);
    let flags = |s: &Session| -> String {
        s.movements
            .iter()
            .map(|m| if m.2 { "1" } else { "0" })
            .collect::<Vec<_>>()
            .join(",")
    };
    assert_ne!(left.movements.len(), right.movements.len());
    let (lp, rp) = (dir.join("left.mcap"), dir.join("right.mcap"));
    write_bag(&lp, &left);
    write_bag(&rp, &right);
    let (ok, text) = run_in_netns(
        "tests/ros/two_arms.py",
        &[
            "--rioc".into(),
            env!("CARGO_BIN_EXE_rioc").into(),
            "--left".into(),
            lp.display().to_string(),
            "--left-movements".into(),
            flags(&left),
            "--right".into(),
            rp.display().to_string(),
            "--right-movements".into(),
            flags(&right),
            "--log-dir".into(),
            dir.display().to_string(),
        ],
        None,
    );
    println!("{text}");
    assert!(ok, "two-arm scenario failed:\n{text}");
}
