//! CDR of the message mirrors against independent decoders/encoders (Python `rosbags` and
//! `mcap-ros2-support`, see tests/reference/msgs_cdr.py), and a mutation test of `decode`.
//!
//! Needs the Python interpreter in `RIOC_PYTHON` (default `.venv/bin/python` in the repo)
//! with rosbags, mcap-ros2-support and numpy installed.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::msgs::{
    decode, encode, CostWeights, DiagnosticArray, DiagnosticStatus, Duration, Header, JointSample,
    JointState, JointTrajectory, JointTrajectoryPoint, KeyValue, MsgError, RosMessage,
    SubjectWeights, Time,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> PathBuf {
    match std::env::var_os("RIOC_PYTHON") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"),
    }
}

fn run_reference(args: &[&str]) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/msgs_cdr.py");
    let out = Command::new(python())
        .arg(&script)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {} (set RIOC_PYTHON): {e}", python().display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{} {args:?} failed\nstdout: {stdout}\nstderr: {}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn tmp_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{}-{name}", std::process::id()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex from python"))
        .collect()
}

/// Random values with awkward cases: subnormals, extremes, signed zero, canonical NaN.
fn float(rng: &mut StdRng) -> f64 {
    match rng.random_range(0..10) {
        0 => f64::NAN,
        1 => -0.0,
        2 => 5e-324,
        3 => f64::MAX,
        4 => rng.random_range(-1.0..1.0),
        _ => loop {
            let v = f64::from_bits(rng.random::<u64>());
            if v.is_finite() {
                break v;
            }
        },
    }
}

fn floats(rng: &mut StdRng, n: usize) -> Vec<f64> {
    (0..n).map(|_| float(rng)).collect()
}

fn some_floats(rng: &mut StdRng, max: usize) -> Vec<f64> {
    let n = rng.random_range(0..max);
    floats(rng, n)
}

fn string(rng: &mut StdRng) -> String {
    const PARTS: [&str; 8] = ["a", "shoulder", "_", "Z9", "é", "肘", " ", "\u{1F600}"];
    (0..rng.random_range(0..5))
        .map(|_| PARTS[rng.random_range(0..PARTS.len())])
        .collect()
}

fn strings(rng: &mut StdRng, n: usize) -> Vec<String> {
    (0..n).map(|_| string(rng)).collect()
}

fn time(rng: &mut StdRng) -> Time {
    Time {
        sec: rng.random(),
        nanosec: rng.random_range(0..1_000_000_000),
    }
}

fn header(rng: &mut StdRng) -> Header {
    Header::new(time(rng), string(rng))
}

fn joint_state(rng: &mut StdRng) -> JointState {
    let n = rng.random_range(0..4);
    JointState {
        header: header(rng),
        name: strings(rng, n),
        position: floats(rng, n),
        velocity: some_floats(rng, 4),
        effort: some_floats(rng, 4),
    }
}

fn trajectory(rng: &mut StdRng) -> JointTrajectory {
    let n = rng.random_range(0..3);
    JointTrajectory {
        header: header(rng),
        joint_names: strings(rng, n),
        points: (0..rng.random_range(0..4))
            .map(|_| JointTrajectoryPoint {
                positions: floats(rng, n),
                velocities: some_floats(rng, 3),
                accelerations: some_floats(rng, 3),
                effort: some_floats(rng, 2),
                time_from_start: Duration {
                    sec: rng.random(),
                    nanosec: rng.random_range(0..1_000_000_000),
                },
            })
            .collect(),
    }
}

fn diagnostics(rng: &mut StdRng) -> DiagnosticArray {
    DiagnosticArray {
        header: header(rng),
        status: (0..rng.random_range(0..3))
            .map(|_| DiagnosticStatus {
                level: rng.random_range(0..4),
                name: string(rng),
                message: string(rng),
                hardware_id: string(rng),
                values: (0..rng.random_range(0..3))
                    .map(|_| KeyValue::new(string(rng), string(rng)))
                    .collect(),
            })
            .collect(),
    }
}

fn cost_weights(rng: &mut StdRng) -> CostWeights {
    let n = rng.random_range(0..4);
    CostWeights {
        header: header(rng),
        segment_id: rng.random(),
        segment_start: time(rng),
        segment_end: time(rng),
        cost_names: strings(rng, n),
        weights: floats(rng, n),
        weight_std: floats(rng, n),
        rmse_deg: float(rng),
        status: rng.random_range(0..6),
        reason: string(rng),
        doc_solves: rng.random(),
        solve_time_s: float(rng),
        method: ["rioc", "bilevel"][rng.random_range(0..2)].to_string(),
        singular_values: some_floats(rng, 4),
        noise_deg: some_floats(rng, 4),
        within_noise: rng.random(),
        fit_ratio: float(rng),
        continues_previous: rng.random(),
    }
}

fn subject_weights(rng: &mut StdRng) -> SubjectWeights {
    let n = rng.random_range(0..4);
    let excluded = rng.random_range(0..3);
    SubjectWeights {
        header: header(rng),
        estimate_id: rng.random(),
        movements_used: rng.random_range(0..20),
        used_segment_ids: (0..n).map(|_| rng.random()).collect(),
        excluded_segment_ids: (0..excluded).map(|_| rng.random()).collect(),
        excluded_reasons: strings(rng, excluded),
        cost_names: strings(rng, n),
        weights: floats(rng, n),
        weight_std: floats(rng, n),
        covariance: floats(rng, n * n),
        singular_values: some_floats(rng, 4),
        condition: float(rng),
        last_segment_id: rng.random(),
        last_consistency_statistic: float(rng),
        last_consistency_p_value: float(rng),
        last_consistent: rng.random(),
    }
}

fn case<T: RosMessage>(msg: &T) -> Value {
    json!({
        "type": T::TYPE_NAME,
        "schema": T::schema_text(),
        "cdr_hex": hex(&encode(msg).expect("encodable")),
        "value": serde_json::to_value(msg).expect("json"),
    })
}

#[test]
fn rust_bytes_decode_and_reencode_in_python() {
    let mut rng = StdRng::seed_from_u64(7);
    // Fixed edge cases first: all-empty messages and a typical JointState.
    let mut cases = vec![
        case(&JointState::default()),
        case(&JointTrajectory::default()),
        case(&DiagnosticArray::default()),
        case(&CostWeights::default()),
        case(&SubjectWeights::default()),
    ];
    cases.push(case(&JointState {
        header: Header::new(
            Time {
                sec: 1_700_000_000,
                nanosec: 5,
            },
            "base_link",
        ),
        name: vec!["shoulder".into(), "elbow".into()],
        position: vec![0.5, -1.25],
        velocity: vec![],
        effort: vec![],
    }));
    for _ in 0..12 {
        cases.push(case(&joint_state(&mut rng)));
        cases.push(case(&trajectory(&mut rng)));
        cases.push(case(&diagnostics(&mut rng)));
        cases.push(case(&cost_weights(&mut rng)));
        cases.push(case(&subject_weights(&mut rng)));
        cases.push(case(&header(&mut rng)));
        cases.push(case(&time(&mut rng)));
    }
    let n = cases.len();
    let path = tmp_file("rust_cases.json");
    std::fs::write(&path, json!({ "cases": cases }).to_string()).expect("write cases");
    let out = run_reference(&["check", path.to_str().expect("utf-8 path")]);
    let summary: Value = serde_json::from_str(out.trim()).expect("summary json");
    assert_eq!(summary["checked"], json!(n), "{out}");
    assert_eq!(summary["errors"], json!(0), "{out}");
    let _ = std::fs::remove_file(&path);
}

fn check_python_case<T: RosMessage + PartialEq + std::fmt::Debug>(raw: &[u8], value: &Value) {
    let msg: T = decode(raw).unwrap_or_else(|e| panic!("{}: {e}", T::TYPE_NAME));
    let expected: T = serde_json::from_value(value.clone()).expect("value fits the Rust type");
    assert_eq!(msg, expected, "{}", T::TYPE_NAME);
    assert_eq!(
        encode(&msg).expect("encodable"),
        raw,
        "{} re-encoding",
        T::TYPE_NAME
    );
}

#[test]
fn python_bytes_decode_in_rust() {
    let path = tmp_file("python_cases.json");
    run_reference(&["make", path.to_str().expect("utf-8 path")]);
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
    let cases = doc["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 48);
    for c in cases {
        let raw = unhex(c["cdr_hex"].as_str().expect("hex"));
        let v = &c["value"];
        match c["type"].as_str().expect("type") {
            JointState::TYPE_NAME => check_python_case::<JointState>(&raw, v),
            JointTrajectory::TYPE_NAME => check_python_case::<JointTrajectory>(&raw, v),
            DiagnosticArray::TYPE_NAME => check_python_case::<DiagnosticArray>(&raw, v),
            CostWeights::TYPE_NAME => check_python_case::<CostWeights>(&raw, v),
            SubjectWeights::TYPE_NAME => check_python_case::<SubjectWeights>(&raw, v),
            Header::TYPE_NAME => check_python_case::<Header>(&raw, v),
            other => panic!("unexpected type {other}"),
        }
    }
    let _ = std::fs::remove_file(&path);
}

/// Decodes every mutation; returns (ok, err) counts. A panic fails the test.
fn mutate_and_decode<T: DeserializeOwned + Serialize>(
    rng: &mut StdRng,
    valid: &[u8],
    rounds: usize,
) -> (usize, usize) {
    let (mut ok, mut err) = (0, 0);
    for _ in 0..rounds {
        let mut bytes = valid.to_vec();
        match rng.random_range(0..5) {
            0 => bytes.truncate(rng.random_range(0..valid.len())),
            1 => {
                for _ in 0..rng.random_range(1..4) {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] ^= 1 << rng.random_range(0..8);
                }
            }
            2 => {
                // Plant a huge or odd length where a u32 may sit.
                let i = rng.random_range(0..bytes.len().saturating_sub(4).max(1));
                let v: u32 = [u32::MAX, 0x7fff_ffff, 1 << 20, 0, 3][rng.random_range(0..5)];
                let end = (i + 4).min(bytes.len());
                bytes[i..end].copy_from_slice(&v.to_le_bytes()[..end - i]);
            }
            3 => {
                let i = rng.random_range(0..=bytes.len());
                let extra: Vec<u8> = (0..rng.random_range(1..9)).map(|_| rng.random()).collect();
                bytes.splice(i..i, extra);
            }
            _ => bytes = (0..rng.random_range(0..64)).map(|_| rng.random()).collect(),
        }
        match decode::<T>(&bytes) {
            Ok(msg) => {
                encode(&msg).expect("a decoded message re-encodes");
                ok += 1;
            }
            Err(e) => {
                assert!(!e.to_string().is_empty());
                err += 1;
            }
        }
    }
    (ok, err)
}

#[test]
fn mutated_cdr_never_panics() {
    let mut rng = StdRng::seed_from_u64(99);
    let mut totals = (0, 0);
    for _ in 0..20 {
        let js = encode(&joint_state(&mut rng)).expect("encodable");
        let cw = encode(&cost_weights(&mut rng)).expect("encodable");
        let tr = encode(&trajectory(&mut rng)).expect("encodable");
        let da = encode(&diagnostics(&mut rng)).expect("encodable");
        let sw = encode(&subject_weights(&mut rng)).expect("encodable");
        for (ok, err) in [
            mutate_and_decode::<JointState>(&mut rng, &js, 500),
            mutate_and_decode::<CostWeights>(&mut rng, &cw, 500),
            mutate_and_decode::<JointTrajectory>(&mut rng, &tr, 500),
            mutate_and_decode::<DiagnosticArray>(&mut rng, &da, 500),
            mutate_and_decode::<SubjectWeights>(&mut rng, &sw, 500),
        ] {
            totals = (totals.0 + ok, totals.1 + err);
        }
    }
    // Both outcomes must occur, or the mutations are not exercising the decoder.
    assert!(totals.0 > 1000 && totals.1 > 10000, "ok/err = {totals:?}");
}

#[test]
fn truncations_of_a_joint_state_are_errors_never_values() {
    let msg = JointState {
        header: Header::new(Time { sec: 3, nanosec: 4 }, "f"),
        name: vec!["shoulder".into(), "elbow".into()],
        position: vec![0.1, 0.2],
        velocity: vec![1.0, 2.0],
        effort: vec![],
    };
    let bytes = encode(&msg).expect("encodable");
    for len in 0..bytes.len() {
        let err = decode::<JointState>(&bytes[..len]).expect_err("truncated");
        let expected_kind = if len < 4 {
            matches!(err, MsgError::NoHeader { .. })
        } else {
            matches!(err, MsgError::Truncated { .. })
        };
        assert!(expected_kind, "length {len}: {err}");
    }
    let back: JointState = decode(&bytes).expect("full message");
    let sample = JointSample::try_from(&back).expect("valid sample");
    assert_eq!(sample.joint("elbow"), Some((0.2, Some(2.0))));
}
