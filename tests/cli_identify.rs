//! The `rioc identify` and `rioc synth` commands, run as the built binary on good and bad
//! input: good runs produce the report schema (and a figure), bad ones fail with a message
//! that names the problem, never with a panic. Rests in the CSV give the noise; movements
//! that do not end at rest on the bar are rejected (exit 1) with the failed test named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_rioc");

fn config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/arm.yaml")
}

/// A fresh scratch directory per test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rioc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

fn rioc(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run rioc")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs and expects failure with every `needles` in stderr (and no panic).
fn expect_error(args: &[&str], needles: &[&str]) {
    let o = rioc(args);
    let err = stderr(&o);
    assert!(
        !o.status.success(),
        "expected failure for {args:?}, stderr: {err}"
    );
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks `{n}`:\n{err}");
    }
}

fn synth(dir: &Path, extra: &[&str]) -> PathBuf {
    let out = dir.join("obs.csv");
    let cfg = config();
    let mut args = vec![
        "synth",
        "--config",
        cfg.to_str().expect("utf-8 path"),
        "--q-init",
        "-1.2,0.5",
        "--bar-x",
        "0.55",
        "--duration",
        "1.0",
        "--weights",
        "0.1,0.2,0.1,0.1,0.2,0.2,0.1",
        "--nodes",
        "30",
        "--rate",
        "50",
        "--rest",
        "0",
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let o = rioc(&args);
    assert!(o.status.success(), "synth failed: {}", stderr(&o));
    out
}

fn check_report(path: &Path, method: &str) -> rioc::report::Report {
    let text = std::fs::read_to_string(path).expect("report written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("report is JSON");
    let seg = &json["segments"][0];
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
        assert!(seg.get(key).is_some(), "segment lacks `{key}`: {seg}");
    }
    assert_eq!(json["segments"].as_array().map(Vec::len), Some(1));
    assert_eq!(seg["method"], method);
    assert_eq!(seg["start"].as_f64(), Some(0.0));
    assert!(
        (seg["end"].as_f64().unwrap_or(0.0) - 1.0).abs() < 1e-12,
        "{seg}"
    );
    let report: rioc::report::Report = serde_json::from_str(&text).expect("report schema");
    let s = &report.segments[0];
    assert_eq!(s.weights.len(), 7);
    let names: Vec<&str> = rioc::arm::CostTerm::ALL.iter().map(|k| k.name()).collect();
    assert!(
        s.weights.keys().all(|k| names.contains(&k.as_str())),
        "{:?}",
        s.weights
    );
    assert!((s.weights.values().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(s.weights.values().all(|&w| w >= 0.0));
    assert!(s.doc_solves >= 1);
    assert!(s.rmse_deg.is_some_and(|r| r.is_finite()));
    report
}

#[test]
fn synth_then_identify_rioc_writes_report_and_plot() {
    let dir = scratch("good");
    let obs = synth(&dir, &["--noise-deg", "0.2", "--seed", "3"]);
    let text = std::fs::read_to_string(&obs).expect("csv");
    assert!(text.starts_with("t,shoulder,elbow\n"), "{}", &text[..40]);
    assert_eq!(text.lines().count(), 1 + 51, "1 s at 50 Hz: 51 samples");

    let report = dir.join("report.json");
    let fig = dir.join("fig.svg");
    let cfg = config();
    let o = rioc(&[
        "identify",
        "--config",
        cfg.to_str().expect("utf-8"),
        "--input",
        obs.to_str().expect("utf-8"),
        "--bar-x",
        "0.55",
        "--nodes",
        "30",
        "--out",
        report.to_str().expect("utf-8"),
        "--plot",
        fig.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "identify failed: {}", stderr(&o));
    let r = check_report(&report, "rioc");
    let s = &r.segments[0];
    assert!(!s.singular_values.is_empty());
    assert_eq!(s.weight_std.len(), 7);
    // 0.2 deg of noise: the reconstruction fits to about the noise level.
    let rmse = s.rmse_deg.unwrap_or(f64::NAN);
    assert!(rmse > 0.1 && rmse < 0.3, "rmse {rmse}");
    let svg = std::fs::read_to_string(&fig).expect("figure written");
    assert!(svg.starts_with("<svg") && svg.contains("joint_velocity") && svg.contains("elbow"));
    // Without --out the report goes to standard output.
    let o = rioc(&[
        "identify",
        "--config",
        cfg.to_str().expect("utf-8"),
        "--input",
        obs.to_str().expect("utf-8"),
        "--bar-x",
        "0.55",
        "--nodes",
        "30",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout: rioc::report::Report = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert_eq!(stdout.segments.len(), 1);
}

#[test]
fn identify_bilevel_writes_the_same_schema() {
    let dir = scratch("bilevel");
    let obs = synth(&dir, &[]);
    let report = dir.join("report.json");
    let cfg = config();
    let o = rioc(&[
        "identify",
        "--config",
        cfg.to_str().expect("utf-8"),
        "--input",
        obs.to_str().expect("utf-8"),
        "--bar-x",
        "0.55",
        "--nodes",
        "30",
        "--method",
        "bilevel",
        "--out",
        report.to_str().expect("utf-8"),
    ]);
    // Exit 0 when converged, 1 when it stopped on a budget (the report is written either way).
    let r = check_report(&report, "bilevel");
    let code = if r.segments[0].status == rioc::report::SegmentStatus::Converged {
        0
    } else {
        1
    };
    assert_eq!(o.status.code(), Some(code), "identify: {}", stderr(&o));
    assert!(
        r.segments[0].doc_solves > 20,
        "derivative-free: many DOC solves"
    );
}

#[test]
fn bad_csv_files_are_named() {
    let dir = scratch("badcsv");
    let cfg = config();
    let good =
        "t,shoulder,elbow\n0,-1.2,0.5\n0.1,-1.1,0.6\n0.2,-1.0,0.7\n0.3,-0.9,0.8\n0.4,-0.8,0.9\n";
    let cases: [(&str, String, &[&str]); 8] = [
        (
            "missing_col.csv",
            good.replace("t,shoulder,elbow", "t,shoulder"),
            &["no column `elbow`"],
        ),
        (
            "no_header.csv",
            good.replace("t,shoulder,elbow\n", ""),
            &["missing header", "line 1"],
        ),
        (
            "nan.csv",
            good.replace("0.2,-1.0", "0.2,NaN"),
            &["line 4, column `shoulder`", "not finite"],
        ),
        (
            "time.csv",
            good.replace("0.3,", "0.2,"),
            &["line 5", "does not increase"],
        ),
        (
            "few.csv",
            "t,shoulder,elbow\n0,1,1\n1,1,1\n".to_string(),
            &["only 2 samples"],
        ),
        (
            "text.csv",
            good.replace("0.7", "seven"),
            &["line 4, column `elbow`", "`seven`"],
        ),
        (
            "short_row.csv",
            good.replace("0.1,-1.1,0.6", "0.1,-1.1"),
            &["line 3", "found 2"],
        ),
        ("empty.csv", String::new(), &["empty"]),
    ];
    for (name, text, needles) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write csv");
        let mut all = vec![name];
        all.extend_from_slice(needles);
        expect_error(
            &[
                "identify",
                "--config",
                cfg.to_str().expect("utf-8"),
                "--input",
                path.to_str().expect("utf-8"),
                "--bar-x",
                "0.55",
            ],
            &all,
        );
    }
    let missing = dir.join("absent.csv");
    expect_error(
        &[
            "identify",
            "--config",
            cfg.to_str().expect("utf-8"),
            "--input",
            missing.to_str().expect("utf-8"),
            "--bar-x",
            "0.55",
        ],
        &["absent.csv"],
    );
}

#[test]
fn bad_arguments_are_named() {
    let dir = scratch("badargs");
    let obs = dir.join("obs.csv");
    std::fs::write(
        &obs,
        "t,shoulder,elbow\n0,-1.2,0.5\n0.1,-1.1,0.6\n0.2,-1.0,0.7\n0.3,-0.9,0.8\n0.4,-0.8,0.9\n",
    )
    .expect("write");
    let cfg = config();
    let cfg = cfg.to_str().expect("utf-8");
    let input = obs.to_str().expect("utf-8");
    let out = dir.join("o.csv");
    let out = out.to_str().expect("utf-8");
    expect_error(
        &[
            "identify", "--config", cfg, "--input", input, "--bar-x", "abc",
        ],
        &["--bar-x", "abc"],
    );
    expect_error(
        &["identify", "--config", cfg, "--bar-x", "0.55"],
        &["--input"],
    );
    expect_error(
        &[
            "identify", "--config", cfg, "--input", input, "--bar-x", "0.55", "--method", "newton",
        ],
        &["newton", "rioc", "bilevel"],
    );
    expect_error(
        &[
            "identify", "--config", cfg, "--input", input, "--bar-x", "0.55", "--nodes", "2",
        ],
        &["nodes"],
    );
    expect_error(
        &[
            "identify",
            "--config",
            "/nonexistent/arm.yaml",
            "--input",
            input,
            "--bar-x",
            "0.55",
        ],
        &["/nonexistent/arm.yaml"],
    );
    let base = [
        "synth",
        "--config",
        cfg,
        "--q-init",
        "-1.2,0.5",
        "--bar-x",
        "0.55",
        "--duration",
        "1",
        "--out",
        out,
    ];
    let with = |extra: &[&'static str]| -> Vec<String> {
        base.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let run = |args: Vec<String>, needles: &[&str]| {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        expect_error(&refs, needles);
    };
    run(
        with(&["--weights", "0.5,0.5"]),
        &["--weights", "expected 7"],
    );
    run(
        with(&["--weights", "0.2,0.2,0.2,0.2,0.2,0.2,0.2"]),
        &["sum to 1", "1.4"],
    );
    run(
        with(&["--weights", "-0.1,0.2,0.2,0.2,0.2,0.2,0.1"]),
        &["joint_velocity", "negative"],
    );
    run(
        with(&[
            "--weights",
            "0.1,0.2,0.1,0.1,0.2,0.2,0.1",
            "--noise-deg",
            "-1",
        ]),
        &["--noise-deg", ">= 0"],
    );
    run(
        with(&["--weights", "0.1,0.2,0.1,0.1,0.2,0.2,0.1", "--rate", "0"]),
        &["--rate", "> 0"],
    );
    expect_error(
        &[
            "synth",
            "--config",
            cfg,
            "--q-init",
            "-1.2",
            "--bar-x",
            "0.55",
            "--duration",
            "1",
            "--weights",
            "0.1,0.2,0.1,0.1,0.2,0.2,0.1",
            "--out",
            out,
        ],
        &["--q-init", "expected 2"],
    );
    // The `ioc` section of the config: unknown and bad fields are named.
    let full_cfg = std::fs::read_to_string(config()).expect("config");
    let base_cfg = &full_cfg[..full_cfg.find("\nioc:").expect("config has an ioc section")];
    for (name, section, needle) in [
        ("unknown.yaml", "ioc:\n  bogus_field: 1\n", "bogus_field"),
        ("bad.yaml", "ioc:\n  nodes: 3\n", "nodes"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, format!("{base_cfg}\n{section}")).expect("write config");
        let path = path.to_str().expect("utf-8");
        expect_error(
            &[
                "identify", "--config", path, "--input", input, "--bar-x", "0.55",
            ],
            &[name, "ioc", needle],
        );
    }
    // A start posture outside the joint limits is a DOC set-up error naming q_init.
    expect_error(
        &[
            "synth",
            "--config",
            cfg,
            "--q-init",
            "-2.0,0.5",
            "--bar-x",
            "0.55",
            "--duration",
            "1",
            "--weights",
            "0.1,0.2,0.1,0.1,0.2,0.2,0.1",
            "--out",
            out,
        ],
        &["q_init"],
    );
}

/// `rioc synth` at 100 Hz with its default rests (0.3 s before and after).
fn synth_rested(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let cfg = config();
    let mut args = vec![
        "synth",
        "--config",
        cfg.to_str().expect("utf-8 path"),
        "--q-init",
        "-1.2,0.5",
        "--bar-x",
        "0.55",
        "--duration",
        "1.0",
        "--weights",
        "0.1,0.2,0.1,0.1,0.2,0.2,0.1",
        "--nodes",
        "30",
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let o = rioc(&args);
    assert!(o.status.success(), "synth failed: {}", stderr(&o));
    out
}

/// Runs `identify` on `input` and returns the exit code, the report's only segment (as
/// JSON) and stderr.
fn identify(dir: &Path, input: &Path, extra: &[&str]) -> (Option<i32>, serde_json::Value, String) {
    let report = dir.join(format!(
        "{}.json",
        input
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("report")
    ));
    let cfg = config();
    let mut args = vec![
        "identify",
        "--config",
        cfg.to_str().expect("utf-8"),
        "--input",
        input.to_str().expect("utf-8"),
        "--nodes",
        "30",
        "--out",
        report.to_str().expect("utf-8"),
    ];
    if !extra.contains(&"--bar-x") {
        args.extend_from_slice(&["--bar-x", "0.55"]);
    }
    args.extend_from_slice(extra);
    let o = rioc(&args);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    let text = std::fs::read_to_string(&report).unwrap_or_else(|_| panic!("no report: {err}"));
    let json: serde_json::Value = serde_json::from_str(&text).expect("report is JSON");
    (o.status.code(), json["segments"][0].clone(), err)
}

fn lines(path: &Path) -> (String, Vec<String>) {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut it = text.lines().map(str::to_string);
    let header = it.next().expect("header");
    (header, it.filter(|l| !l.is_empty()).collect())
}

fn write_lines(path: &Path, header: &str, rows: &[String]) {
    std::fs::write(path, format!("{header}\n{}\n", rows.join("\n"))).expect("write csv");
}

#[test]
fn rests_give_the_noise_and_the_movement_converges() {
    let dir = scratch("rests");
    for (seed, noise) in [("3", 0.3), ("4", 0.6)] {
        let obs = synth_rested(
            &dir,
            &format!("rested{seed}.csv"),
            &["--noise-deg", &noise.to_string(), "--seed", seed],
        );
        let (_, rows) = lines(&obs);
        assert_eq!(rows.len(), 30 + 101 + 30, "0.3 s + 1 s + 0.3 s at 100 Hz");
        let (code, seg, err) = identify(&dir, &obs, &[]);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(seg["status"], "converged", "{seg}");
        assert_eq!(seg["noise_source"], "measured", "{seg}");
        let measured: Vec<f64> = seg["noise_deg"]
            .as_array()
            .expect("noise_deg")
            .iter()
            .filter_map(|v| v.as_f64())
            .collect();
        assert_eq!(measured.len(), 2, "{seg}");
        for m in &measured {
            assert!(
                (m / noise - 1.0).abs() < 0.3,
                "noise {measured:?} for {noise} deg"
            );
        }
        assert!(
            seg["within_noise"].is_boolean() && seg["fit_ratio"].is_number(),
            "{seg}"
        );
        // The rests are trimmed: the movement starts near 0.3 s and ends near 1.3 s.
        let (start, end) = (
            seg["start"].as_f64().unwrap_or(-1.0),
            seg["end"].as_f64().unwrap_or(-1.0),
        );
        assert!(
            (start - 0.3).abs() < 0.15 && (end - 1.3).abs() < 0.1,
            "{start} {end}"
        );
        let reason = seg["reason"].as_str().unwrap_or("");
        assert!(
            reason.contains("rest before") && reason.contains("measured on"),
            "{reason}"
        );
    }
}

#[test]
fn movements_not_ending_at_rest_on_the_bar_are_rejected() {
    let dir = scratch("reject");
    let obs = synth_rested(&dir, "good.csv", &["--noise-deg", "0.3", "--seed", "5"]);
    let (header, rows) = lines(&obs);
    // Cut off halfway through the movement (rest before kept).
    let cut = dir.join("cut.csv");
    write_lines(&cut, &header, &rows[..30 + 50]);
    // Played backwards: the same times, the angles in reverse order.
    let back = dir.join("backwards.csv");
    let split = |r: &String| {
        r.split_once(',')
            .map(|(t, q)| (t.to_string(), q.to_string()))
    };
    let parts: Vec<(String, String)> = rows.iter().filter_map(split).collect();
    let reversed: Vec<String> = parts
        .iter()
        .zip(parts.iter().rev())
        .map(|((t, _), (_, q))| format!("{t},{q}"))
        .collect();
    write_lines(&back, &header, &reversed);
    // The same truncation and reversal without rests.
    let bare = dir.join("bare.csv");
    write_lines(&bare, &header, &rows[30..131]);
    let bare_cut = dir.join("bare_cut.csv");
    write_lines(&bare_cut, &header, &rows[30..80]);
    let bare_back = dir.join("bare_back.csv");
    write_lines(&bare_back, &header, &reversed[30..131]);
    let cases: [(&Path, &[&str]); 6] = [
        (&cut, &[]),
        (&back, &[]),
        (&obs, &["--bar-x", "0.5"]),
        (&bare_cut, &["--noise-deg", "0.3"]),
        (&bare_back, &[]),
        (&bare, &["--bar-x", "0.58"]),
    ];
    for (input, extra) in cases {
        let (code, seg, err) = identify(&dir, input, extra);
        assert_eq!(code, Some(1), "{input:?} {extra:?}: {err}");
        let status = seg["status"].as_str().unwrap_or("");
        assert!(
            status == "rejected" || status == "poor_fit",
            "{input:?}: {seg}"
        );
        let reason = seg["reason"].as_str().unwrap_or("");
        assert!(
            reason.starts_with("pointing test") || reason.starts_with("at-rest test"),
            "{input:?} {extra:?}: {reason}"
        );
        assert!(
            reason.contains(" m from the bar") || reason.contains("rad/s"),
            "{reason}"
        );
        assert!(err.contains("rejected"), "{err}");
    }
    // The complete movement without rests passes the tests.
    let (code, seg, err) = identify(&dir, &bare, &["--noise-deg", "0.3"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(seg["status"], "converged");
}

#[test]
fn without_rests_the_noise_comes_from_the_option_or_the_fit() {
    let dir = scratch("norest");
    let obs = synth_rested(
        &dir,
        "bare.csv",
        &["--noise-deg", "0.3", "--seed", "6", "--rest", "0"],
    );
    let (code, seg, err) = identify(&dir, &obs, &["--noise-deg", "0.3"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(seg["noise_source"], "measured");
    assert_eq!(seg["noise_deg"], serde_json::json!([0.3, 0.3]));
    assert!(
        seg["within_noise"].is_boolean(),
        "within_noise reported: {seg}"
    );
    let reason = seg["reason"].as_str().unwrap_or("");
    assert!(
        reason.contains("within noise") && reason.contains("--noise-deg"),
        "{reason}"
    );

    let (code, seg, err) = identify(&dir, &obs, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(seg["noise_source"], "fit_residual");
    assert!(seg.get("within_noise").is_none_or(|v| v.is_null()), "{seg}");
    let reason = seg["reason"].as_str().unwrap_or("");
    assert!(reason.contains("warning: no measured noise"), "{reason}");
}

#[test]
fn bad_noise_options_and_several_movements_are_input_errors() {
    let dir = scratch("badnoise");
    let obs = synth_rested(&dir, "obs.csv", &["--noise-deg", "0.3", "--seed", "7"]);
    let cfg = config();
    let cfg = cfg.to_str().expect("utf-8");
    let input = obs.to_str().expect("utf-8");
    let base = [
        "identify", "--config", cfg, "--input", input, "--bar-x", "0.55",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    for (extra, needles) in [
        (
            &["--noise-deg", "0.1,0.2,0.3"][..],
            &["--noise-deg", "1 or 2"][..],
        ),
        (&["--noise-deg", "-0.1"], &["--noise-deg", ">= 0"]),
        (&["--model-tolerance-deg", "x"], &["--model-tolerance-deg"]),
    ] {
        let args = with(extra);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = rioc(&refs);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        for n in needles {
            assert!(stderr(&o).contains(n), "{extra:?}: {}", stderr(&o));
        }
    }
    // A pointing movement followed by its return: two movements in one file.
    let (header, rows) = lines(&obs);
    let step = 0.01;
    let t_last: f64 = rows
        .last()
        .and_then(|r| r.split(',').next())
        .and_then(|t| t.parse().ok())
        .expect("time");
    let mut both = rows.clone();
    for (k, r) in rows.iter().rev().enumerate() {
        let q = r.split_once(',').map(|(_, q)| q).expect("row");
        both.push(format!("{},{q}", t_last + step * (k + 1) as f64));
    }
    let two = dir.join("two.csv");
    write_lines(&two, &header, &both);
    let o = rioc(&[
        "identify",
        "--config",
        cfg,
        "--input",
        two.to_str().expect("utf-8"),
        "--bar-x",
        "0.55",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("2 movements") && stderr(&o).contains("two.csv"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn help_lists_the_exit_codes() {
    let o = rioc(&["identify", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "Exit codes",
        "0  every movement converged",
        "1  any other status",
        "2  usage or input error",
        "--noise-deg",
        "--model-tolerance-deg",
    ] {
        assert!(help.contains(needle), "help lacks `{needle}`:\n{help}");
    }
}
