//! The "Use it from your ROS 2 system" material: the rclpy consumer
//! (launch-scripts/weights_listener.py) and the README's copy of it compile, and the
//! Foxglove layout (config/foxglove_layout.json) is well formed, plots only topics the node
//! publishes (default node name) and labels each weight index with the name the messages
//! carry at that index.
//!
//! Needs `RIOC_PYTHON` (default `.venv/bin/python`).

use serde_json::Value;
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

fn compiles(name: &str, source: &str) {
    let out = Command::new(python())
        .args([
            "-c",
            "import sys; compile(sys.stdin.read(), sys.argv[1], 'exec')",
            name,
        ])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .and_then(|mut child| {
            use std::io::Write;
            child
                .stdin
                .take()
                .map(|mut s| s.write_all(source.as_bytes()));
            child.wait_with_output()
        })
        .unwrap_or_else(|e| panic!("cannot run {} (set RIOC_PYTHON): {e}", python().display()));
    assert!(
        out.status.success(),
        "{name} does not compile: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn rclpy_consumer_and_readme_example_compile() {
    let file = std::fs::read_to_string(repo().join("launch-scripts/weights_listener.py"))
        .expect("weights_listener.py");
    compiles("weights_listener.py", &file);
    let readme = std::fs::read_to_string(repo().join("README.md")).expect("README");
    let section = readme
        .split("## Use it from your ROS 2 system")
        .nth(1)
        .expect("README section");
    let block = section
        .split("```python\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("python block in the section");
    assert!(block.lines().count() <= 25, "README example too long");
    for needed in [
        "CostWeights",
        "SubjectWeights",
        "TRANSIENT_LOCAL",
        "rioc/cost_weights",
    ] {
        assert!(block.contains(needed), "README example lacks {needed}");
    }
    compiles("README example", block);
}

fn panels(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(split) => {
            for side in ["first", "second"] {
                panels(&split[side], out);
            }
        }
        other => panic!("bad layout node {other}"),
    }
}

#[test]
fn foxglove_layout_plots_the_node_topics() {
    let text = std::fs::read_to_string(repo().join("config/foxglove_layout.json")).expect("layout");
    let layout: Value = serde_json::from_str(&text).expect("layout json");
    let configs = layout["configById"].as_object().expect("configById");
    let mut ids = Vec::new();
    panels(&layout["layout"], &mut ids);
    assert_eq!(ids.len(), configs.len());
    for id in &ids {
        assert!(configs.contains_key(id), "panel {id} has no config");
    }
    let topics = [
        "/joint_states",
        "/rioc/cost_weights",
        "/rioc/subject_weights",
        "/rioc/reconstruction",
        "/rioc/subject_reconstruction",
    ];
    // CostWeights::from_report puts the cost names in sorted order.
    let mut names: Vec<&str> = rioc::arm::CostTerm::ALL.iter().map(|c| c.name()).collect();
    names.sort();
    let mut weight_plots = 0;
    for (id, cfg) in configs {
        let Some(paths) = cfg["paths"].as_array() else {
            continue;
        };
        for (i, p) in paths.iter().enumerate() {
            let value = p["value"].as_str().expect("path");
            let topic = value.split('.').next().expect("topic");
            assert!(topics.contains(&topic), "{id}: {topic} is not a node topic");
            if value.contains(".weights[") {
                assert_eq!(value, format!("{topic}.weights[{i}]"), "{id}");
                assert_eq!(p["label"].as_str(), Some(names[i]), "{id} index {i}");
            }
        }
        if paths
            .iter()
            .any(|p| p["value"].as_str().is_some_and(|v| v.contains(".weights[")))
        {
            assert_eq!(paths.len(), names.len(), "{id}: one line per weight");
            weight_plots += 1;
        }
    }
    assert_eq!(weight_plots, 2, "per-movement and pooled weights");
}
