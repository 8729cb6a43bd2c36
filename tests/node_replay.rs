//! The replay harness on recordings of DOC movements: library and `rioc replay`.

mod node_support;

use node_support::*;
use rioc::arm::CostTerm;
use rioc::bag;
use rioc::ioc::IocSettings;
use rioc::msgs::{CostWeights, DiagnosticArray, JointState, JointTrajectory};
use rioc::pipeline::{IocIdentifier, Pipeline};
use rioc::replay::{replay, summary_table, ReplayOptions};
use rioc::report::{Method, Report, SegmentStatus};
use rioc::segment::SegmenterSettings;
use std::process::Command;

const STARTS: [[f64; 2]; 2] = [[-1.4, 0.2], [-1.5, 0.5]];

fn identifier() -> IocIdentifier {
    IocIdentifier::new(config(), IocSettings::default(), BAR_X, Method::Rioc)
}

#[test]
fn replay_identifies_each_pointing_movement_and_records_outputs() {
    let dir = scratch("replay_lib");
    let s = session(&config(), &STARTS, 1_700_000_000.0);
    let bag_path = dir.join("in.mcap");
    write_bag(&bag_path, &s);
    let id = identifier();
    let pipeline =
        Pipeline::new(SegmenterSettings::default(), id.target(), Method::Rioc).expect("pipeline");
    let opts = ReplayOptions {
        record: Some(dir.join("out.mcap")),
        ..ReplayOptions::default()
    };
    let out = replay(&bag_path, pipeline, &id, &opts).expect("replay");
    print!("{}", summary_table(&out));
    assert_eq!(out.results.len(), s.movements.len());
    assert_eq!(out.messages, s.t.len() as u64);
    assert_eq!(out.segmenter.dropped_total(), 0);
    assert!(out.damage.is_none());
    for (k, (r, &(start, end, to_bar))) in out.results.iter().zip(&s.movements).enumerate() {
        let rep = &r.report;
        assert_eq!(rep.id, k as u32);
        // Times are seconds from the first message.
        assert!(
            (rep.start - (start - s.t[0])).abs() < 0.06,
            "{} vs {}",
            rep.start,
            start - s.t[0]
        );
        assert!(
            (rep.end - (end - s.t[0])).abs() < 0.06,
            "{} vs {}",
            rep.end,
            end - s.t[0]
        );
        if to_bar {
            assert!(
                matches!(
                    rep.status,
                    SegmentStatus::Converged | SegmentStatus::MaxIterations
                ),
                "segment {k}: {:?} {}",
                rep.status,
                rep.reason
            );
            assert_eq!(rep.weights.len(), 7);
            let sum: f64 = rep.weights.values().sum();
            assert!((sum - 1.0).abs() < 1e-9, "weights sum {sum}");
            let rmse = rep.rmse_deg.expect("rmse");
            // Clean angles: the segment runs from the last sample at rest to the first one
            // on the bar. The generating DOC's first Euler interval does not move
            // (q_1 = q_0 + dt dq_0 with dq_0 = 0), so the segment is one DOC interval
            // (20 ms) shorter than the generating movement: the fit is close, the weights
            // (badly conditioned here, see the singular values) only roughly.
            let truth = WEIGHTS[k / 2];
            let l1: f64 = CostTerm::ALL
                .iter()
                .zip(truth)
                .map(|(c, w)| (rep.weights[c.name()] - w).abs())
                .sum();
            println!(
                "segment {k}: rmse {rmse:.3e} deg, |w - w_true|_1 = {l1:.3}, singular values {:?}",
                rep.singular_values
            );
            assert!(rmse < 0.1, "segment {k}: rmse {rmse} deg");
            assert!(
                (rep.start - (start - s.t[0]) - 0.02).abs() < 1e-6,
                "segment {k} start"
            );
            assert!((rep.end - (end - s.t[0])).abs() < 1e-6, "segment {k} end");
            assert!(r.reconstruction.is_some());
        } else {
            assert_eq!(rep.status, SegmentStatus::Rejected);
            assert!(rep.reason.contains("from the bar"), "{}", rep.reason);
        }
    }
    assert_eq!(out.tally.identified(), 2);
    assert_eq!(out.tally.rejected, 2);

    // The recording: inputs, one CostWeights per segment, trajectories, diagnostics.
    let rec = dir.join("out.mcap");
    let input = bag::read_joint_states(&rec, "/joint_states").expect("input topic");
    assert_eq!(input.messages.len(), s.t.len());
    let cw = bag::read_messages::<CostWeights>(&rec, "/rioc/cost_weights").expect("weights");
    assert_eq!(cw.messages.len(), out.results.len());
    for (k, (_, m)) in cw.messages.iter().enumerate() {
        assert_eq!(m.segment_id, k as u32);
        assert_eq!(m.status, out.results[k].report.status.code());
    }
    let qos = cw.topic.offered_qos().expect("qos");
    assert!(qos[0].reliable && qos[0].transient_local);
    let tr = bag::read_messages::<JointTrajectory>(&rec, "/rioc/reconstruction").expect("traj");
    assert_eq!(tr.messages.len(), 2);
    assert_eq!(tr.messages[0].1.joint_names, ["shoulder", "elbow"]);
    let dg = bag::read_messages::<DiagnosticArray>(&rec, "/diagnostics").expect("diag");
    assert_eq!(dg.messages.len(), 1);
    let _: Option<&JointState> = input.messages.first().map(|m| &m.1);
}

#[test]
fn rioc_replay_command_prints_the_table_and_writes_report_record_and_plots() {
    let dir = scratch("replay_cli");
    let s = session(&config(), &STARTS[..1], 100.0);
    let bag_path = dir.join("in.mcap");
    write_bag(&bag_path, &s);
    let out = Command::new(env!("CARGO_BIN_EXE_rioc"))
        .current_dir(repo())
        .arg("replay")
        .arg(&bag_path)
        .arg("--report")
        .arg(dir.join("report.json"))
        .arg("--record")
        .arg(dir.join("out.mcap"))
        .arg("--plot")
        .arg(dir.join("fig"))
        .output()
        .expect("run rioc");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    println!("{stdout}");
    assert!(stdout.contains("2 segments: 1 identified"), "{stdout}");
    assert!(stdout.contains("rejected"), "{stdout}");
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report");
    let report: Report = serde_json::from_str(&text).expect("report schema");
    assert_eq!(report.segments.len(), 2);
    assert_eq!(report.segments[1].status, SegmentStatus::Rejected);
    let json: serde_json::Value = serde_json::from_str(&text).expect("json");
    for key in [
        "id",
        "start",
        "end",
        "status",
        "weights",
        "weight_std",
        "rmse_deg",
        "solve_time_s",
        "doc_solves",
        "method",
        "singular_values",
    ] {
        assert!(json["segments"][0].get(key).is_some(), "report lacks {key}");
    }
    let svg = std::fs::read_to_string(dir.join("fig/segment_000.svg")).expect("figure");
    assert!(svg.contains("<svg") && svg.contains("reconstructed"));
    assert!(dir.join("out.mcap").exists());
}

fn replay_err(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_rioc"))
        .current_dir(repo())
        .arg("replay")
        .args(args)
        .output()
        .expect("run rioc");
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn rioc_replay_errors_name_the_problem() {
    let dir = scratch("replay_err");
    let e = replay_err(&["/nonexistent/bag.mcap"]);
    assert!(e.contains("/nonexistent/bag.mcap"), "{e}");
    let s = session(&config(), &STARTS[..1], 100.0);
    let bag_path = dir.join("in.mcap");
    write_bag(&bag_path, &s);
    let b = bag_path.to_str().expect("utf-8 path");
    let e = replay_err(&[b, "--topic", "/arm/joint_states"]);
    assert!(
        e.contains("/arm/joint_states") && e.contains("/joint_states"),
        "{e}"
    );
    let e = replay_err(&[b, "-p", "segmenter.onset_speed:=-1"]);
    assert!(e.contains("onset_speed"), "{e}");
    let e = replay_err(&[b, "-p", "arm_config:=/nonexistent/arm.yaml"]);
    assert!(e.contains("/nonexistent/arm.yaml"), "{e}");
    let e = replay_err(&[b, "--params-file", "/nonexistent/node.yaml"]);
    assert!(e.contains("/nonexistent/node.yaml"), "{e}");
}

/// The session written with small chunks (so that a cut loses only the tail).
fn write_small_chunked(path: &std::path::Path, s: &Session) {
    use rioc::msgs::RosMessage;
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(4096))
        .create(file)
        .expect("writer");
    let schema = w
        .add_schema(
            JointState::TYPE_NAME,
            "ros2msg",
            JointState::schema_text().as_bytes(),
        )
        .expect("schema");
    let ch = w
        .add_channel(schema, "/joint_states", "cdr", &Default::default())
        .expect("channel");
    for (k, (ns, m)) in joint_states(s).into_iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: ns,
            publish_time: ns,
        };
        let data = rioc::msgs::encode(&m).expect("cdr");
        w.write_to_known_channel(&header, &data).expect("write");
    }
    w.finish().expect("finish");
}

#[test]
fn a_truncated_bag_keeps_the_results_before_the_damage() {
    let dir = scratch("replay_cut");
    let s = session(&config(), &STARTS, 10.0);
    let full = dir.join("full.mcap");
    write_small_chunked(&full, &s);
    let bytes = std::fs::read(&full).expect("read");
    // Cut in the second pointing movement: the first movement and its return survive.
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 60 / 100]).expect("write");
    let id = identifier();
    let pipeline =
        Pipeline::new(SegmenterSettings::default(), id.target(), Method::Rioc).expect("pipeline");
    let out = replay(&cut, pipeline, &id, &ReplayOptions::default()).expect("replay");
    print!("{}", summary_table(&out));
    let damage = out.damage.as_deref().expect("damage reported");
    assert!(damage.contains("cut.mcap"), "{damage}");
    assert!(
        out.messages > 300 && out.messages < s.t.len() as u64,
        "{}",
        out.messages
    );
    assert!(out.results.len() >= 2, "{} results", out.results.len());
    assert_ne!(out.results[0].report.status, SegmentStatus::Rejected);
    assert_eq!(out.results[1].report.status, SegmentStatus::Rejected);
    // The command says so (once), prints the table, and exits 1: a damaged bag is replayed
    // up to the damage but is not a clean run.
    let run = Command::new(env!("CARGO_BIN_EXE_rioc"))
        .current_dir(repo())
        .arg("replay")
        .arg(&cut)
        .output()
        .expect("run rioc");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.matches("the bag is damaged").count(), 1, "{stderr}");
    assert!(String::from_utf8_lossy(&run.stdout).contains("1 identified"));
    // A file with nothing readable is an error naming it.
    let empty = dir.join("stub.mcap");
    std::fs::write(&empty, &bytes[..40]).expect("write");
    let e = replay_err(&[empty.to_str().expect("utf-8")]);
    assert!(e.contains("stub.mcap"), "{e}");
}
