//! Helpers shared by integration tests: the shipped arm and identification settings, the
//! Python interpreter of the reference venv, and running a reference script
//! (tests/reference/*.py) with one JSON document in and one out.
//!
//! The interpreter is `$RIOC_PYTHON` if set, else `<repo>/.venv/bin/python` (created by
//! `.ci/run`). A missing interpreter fails the test: reference checks never skip silently.

// Each integration test compiles this module separately and uses only part of it.
#![allow(dead_code)]

pub mod scenario;

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Root of the repository (the package directory).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The arm of config/arm.yaml.
pub fn arm_config() -> rioc::arm::ArmConfig {
    rioc::arm::ArmConfig::load(&repo_path("config/arm.yaml")).expect("config/arm.yaml loads")
}

/// The default identification settings on a grid of `nodes` intervals.
pub fn ioc_settings(nodes: usize) -> rioc::ioc::IocSettings {
    rioc::ioc::IocSettings {
        nodes,
        ..rioc::ioc::IocSettings::default()
    }
}

/// One person's weights (every weight >= 0.08), in `CostTerm::ALL` order.
pub const PERSON: [f64; 7] = [0.10, 0.20, 0.08, 0.12, 0.15, 0.25, 0.10];

/// Path of a file given relative to the repository root.
pub fn repo_path(relative: &str) -> PathBuf {
    repo_root().join(relative)
}

/// The Python interpreter that has the reference packages (tests/reference/requirements.txt).
///
/// Panics (failing the test) with instructions when it does not exist.
pub fn python() -> PathBuf {
    let (path, origin) = match std::env::var_os("RIOC_PYTHON") {
        Some(p) if !p.is_empty() => (PathBuf::from(p), "RIOC_PYTHON"),
        _ => (
            repo_path(".venv/bin/python"),
            "the default <repo>/.venv/bin/python",
        ),
    };
    if !path.exists() {
        panic!(
            "Python interpreter for the reference checks not found: {} ({origin}). \
             Run `.ci/run`, or create the venv: `python3 -m venv .venv && \
             .venv/bin/pip install -r tests/reference/requirements.txt`, \
             or point RIOC_PYTHON at an interpreter that has them.",
            path.display()
        );
    }
    path
}

/// Output of a script run: exit status, stdout and stderr.
pub struct ScriptOutput {
    pub success: bool,
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `python <repo>/<script> args...` in the repository root with `stdin` as its input.
pub fn run_script(script: &str, args: &[&str], stdin: &str) -> ScriptOutput {
    let interpreter = python();
    let script_path = repo_path(script);
    assert!(
        script_path.exists(),
        "reference script {} does not exist",
        script_path.display()
    );
    let mut child = Command::new(&interpreter)
        .arg(&script_path)
        .args(args)
        .current_dir(repo_root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", interpreter.display()));
    let mut pipe = child.stdin.take().expect("stdin was requested as a pipe");
    let input = stdin.to_owned();
    // Feed stdin from a thread so that a chatty child cannot deadlock on a full stdout pipe.
    let writer = std::thread::spawn(move || pipe.write_all(input.as_bytes()));
    let output = child
        .wait_with_output()
        .unwrap_or_else(|e| panic!("waiting for {script} failed: {e}"));
    writer
        .join()
        .expect("stdin writer thread panicked")
        .unwrap_or_else(|e| panic!("writing the request to {script} failed: {e}"));
    ScriptOutput {
        success: output.status.success(),
        code: output.status.code(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// Runs a JSON-in / JSON-out reference script and returns its parsed output.
///
/// Panics with the script's stderr when it fails or prints something that is not JSON.
pub fn run_reference(script: &str, input: &serde_json::Value) -> serde_json::Value {
    let out = run_script(script, &[], &input.to_string());
    if !out.success {
        panic!(
            "{script} failed (exit code {:?}):\n{}",
            out.code,
            out.stderr.trim_end()
        );
    }
    serde_json::from_str(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{script} printed invalid JSON ({e}); stdout starts with {:?}; stderr:\n{}",
            out.stdout.chars().take(200).collect::<String>(),
            out.stderr.trim_end()
        )
    })
}
