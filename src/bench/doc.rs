//! `rioc bench doc`: wall time of one arm DOC solve with our IPM against CasADi/IPOPT,
//! measured in the same run (IPOPT through `tests/reference/bench_ipopt.py`, symbolic
//! construction excluded on both sides), at several grid sizes N.
//!
//! Each side solves the same problem (the spec's reference movement by default) from the
//! spec's default initial guess `repeat` times; the table shows the medians, our time per
//! IPM iteration and the ratio IPOPT / ours. On a shared machine only the ratio within one
//! run means anything.

use crate::arm::{ArmConfig, ArmDoc, DocSpec};
use crate::ipm::{IpmSettings, SolveStatus, Workspace};
use crate::kkt::KktBackend;
use anyhow::{bail, Context};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// Arguments of `rioc bench doc`.
#[derive(Debug, Clone, clap::Args)]
pub struct DocBenchArgs {
    /// Arm configuration (sections `arm`, `limits`, `costs`); without it, the built-in
    /// config/arm.yaml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Grid sizes N (number of intervals), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "25,50,100,200,400",
        allow_hyphen_values = true
    )]
    pub nodes: Vec<usize>,
    /// Solves per N and side; the median is reported.
    #[arg(long, default_value_t = 20, allow_hyphen_values = true)]
    pub repeat: usize,
    /// Our KKT back end(s), comma separated: auto, banded, faer_ldlt. The first one is
    /// compared with IPOPT; the others get their own columns.
    #[arg(long, value_delimiter = ',', default_value = "auto", value_parser = parse_backend)]
    pub backend: Vec<KktBackend>,
    /// Skip the IPOPT side (no Python needed).
    #[arg(long)]
    pub no_ipopt: bool,
    /// The folder of the Python references (the repository's tests/reference, which holds
    /// bench_ipopt.py); default `$RIOC_REFERENCE_DIR`, else tests/reference of the working
    /// directory or of the source tree rioc was built from. Without it (or without Python)
    /// only rioc's own columns are printed, with a note.
    #[arg(long, env = "RIOC_REFERENCE_DIR")]
    pub reference_dir: Option<PathBuf>,
    /// Python interpreter with casadi; default `$RIOC_PYTHON`, else `.venv/bin/python`.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Also write the results as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn parse_backend(s: &str) -> Result<KktBackend, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .map_err(|_| format!("unknown KKT back end `{s}` (expected auto, banded or faer_ldlt)"))
}

/// Timing of one side at one N.
#[derive(Debug, Clone, Serialize)]
pub struct SideTiming {
    pub status: String,
    pub iterations: usize,
    pub objective: f64,
    pub median_s: f64,
    pub min_s: f64,
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct DocBenchRow {
    pub nodes: usize,
    /// Ours, one entry per requested back end.
    pub ours: Vec<(KktBackend, SideTiming)>,
    pub ipopt: Option<SideTiming>,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Times `repeat` cold solves (default initial guess, no warm start) of `spec`.
pub fn time_ours(
    config: &ArmConfig,
    spec: &DocSpec,
    backend: KktBackend,
    repeat: usize,
) -> anyhow::Result<SideTiming> {
    let doc = ArmDoc::new(config, spec).context("building the DOC")?;
    let settings = IpmSettings {
        kkt_backend: backend,
        ..IpmSettings::default()
    };
    let mut ws = Workspace::new(&doc, &settings).context("IPM workspace")?;
    let mut times = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let sol = ws.solve(&doc, None);
        times.push(t.elapsed().as_secs_f64());
        last = Some(sol);
    }
    let sol = last.context("repeat must be at least 1")?;
    let min_s = times.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(SideTiming {
        status: format!("{:?}", sol.status),
        iterations: sol.stats.iterations,
        objective: sol.stats.objective,
        median_s: median(&mut times),
        min_s,
    })
}

/// The IPOPT timing script and the interpreter to run it, or why they are not available.
fn ipopt_reference(args: &DocBenchArgs) -> Result<(PathBuf, PathBuf), String> {
    let candidates: Vec<PathBuf> = match &args.reference_dir {
        Some(dir) => vec![dir.clone()],
        None => vec![
            PathBuf::from("tests/reference"),
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference"),
        ],
    };
    let script = candidates
        .iter()
        .map(|d| d.join("bench_ipopt.py"))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            format!(
                "bench_ipopt.py not found in {}; pass --reference-dir or set RIOC_REFERENCE_DIR",
                candidates
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
    let python = python_interpreter(args.python.as_deref());
    if args.python.is_none() && !python.exists() {
        return Err(format!(
            "no Python interpreter with casadi ({} does not exist); pass --python or set \
             RIOC_PYTHON",
            python.display()
        ));
    }
    Ok((python, script))
}

fn python_interpreter(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    match std::env::var_os("RIOC_PYTHON") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => PathBuf::from(".venv/bin/python"),
    }
}

/// Runs the IPOPT script on all cases at once; returns one timing per case.
pub fn time_ipopt(
    args: &DocBenchArgs,
    (python, script): (&Path, &Path),
    config_path: &Path,
    specs: &[DocSpec],
) -> anyhow::Result<Vec<SideTiming>> {
    let cases: Vec<serde_json::Value> = specs
        .iter()
        .map(|s| {
            serde_json::json!({"q_init": s.q_init, "bar_x": s.bar_x, "duration": s.duration,
                "nodes": s.nodes, "weights": s.weights, "final_rest": s.final_rest})
        })
        .collect();
    let request = serde_json::json!({
        "config": config_path.to_string_lossy(),
        "cases": cases,
        "repeat": args.repeat,
    });
    let mut child = Command::new(python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| {
            format!(
                "starting {} {} (set --python or RIOC_PYTHON to an interpreter with casadi, \
                 or pass --no-ipopt)",
                python.display(),
                script.display()
            )
        })?;
    child
        .stdin
        .take()
        .context("stdin of the IPOPT script")?
        .write_all(request.to_string().as_bytes())
        .context("writing the request to the IPOPT script")?;
    let out = child
        .wait_with_output()
        .context("waiting for the IPOPT script")?;
    if !out.status.success() {
        bail!(
            "{} failed ({}): {}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let reply: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("parsing the IPOPT script's JSON output")?;
    let entries = reply["cases"]
        .as_array()
        .context("IPOPT output has no `cases` array")?;
    if entries.len() != specs.len() {
        bail!(
            "IPOPT output has {} cases for {} requested",
            entries.len(),
            specs.len()
        );
    }
    entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let num = |key: &str| {
                e[key]
                    .as_f64()
                    .with_context(|| format!("IPOPT case {i}: field `{key}` missing"))
            };
            Ok(SideTiming {
                status: e["status"].as_str().unwrap_or("?").to_string(),
                iterations: num("iterations")? as usize,
                objective: num("objective")?,
                median_s: num("solve_time_s")?,
                min_s: num("solve_time_min_s")?,
            })
        })
        .collect()
}

/// Formats the table: medians (and minima, less sensitive to other load on the machine)
/// in ms, our median time per IPM iteration in us, and the ratios IPOPT / ours.
pub fn format_table(rows: &[DocBenchRow]) -> String {
    let mut s = String::new();
    let extra: Vec<KktBackend> = rows
        .first()
        .map(|r| r.ours.iter().skip(1).map(|(b, _)| *b).collect())
        .unwrap_or_default();
    s.push_str(
        "|   N | ours it | ours ms (min) | us/iter | IPOPT it | IPOPT ms (min) | ratio (min) | obj. rel. diff |",
    );
    for b in &extra {
        s.push_str(&format!(" {b:?} ms (min) |"));
    }
    s.push('\n');
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|");
    for _ in &extra {
        s.push_str("---:|");
    }
    s.push('\n');
    let ms = |t: &SideTiming| format!("{:.3} ({:.3})", t.median_s * 1e3, t.min_s * 1e3);
    for r in rows {
        let (_, ours) = &r.ours[0];
        let per_iter = ours.median_s * 1e6 / ours.iterations.max(1) as f64;
        let (it, ip_ms, ratio, diff) = match &r.ipopt {
            Some(ip) => (
                ip.iterations.to_string(),
                ms(ip),
                format!(
                    "{:.1} ({:.1})",
                    ip.median_s / ours.median_s,
                    ip.min_s / ours.min_s
                ),
                format!(
                    "{:.1e}",
                    (ip.objective - ours.objective).abs() / ip.objective.abs().max(1e-300)
                ),
            ),
            None => ("-".into(), "-".into(), "-".into(), "-".into()),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} | {} | {} | {} | {} |",
            r.nodes,
            ours.iterations,
            ms(ours),
            per_iter,
            it,
            ip_ms,
            ratio,
            diff
        ));
        for (_, t) in r.ours.iter().skip(1) {
            s.push_str(&format!(" {} |", ms(t)));
        }
        s.push('\n');
    }
    s
}

/// Runs the benchmark and prints the table.
pub fn run(args: &DocBenchArgs) -> anyhow::Result<()> {
    if args.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    if args.nodes.is_empty() || args.nodes.iter().any(|&n| n < 2) {
        bail!(
            "--nodes must list grid sizes of at least 2, got {:?}",
            args.nodes
        );
    }
    if args.backend.is_empty() {
        bail!("--backend needs at least one back end");
    }
    let config = match &args.config {
        Some(path) => {
            ArmConfig::load(path).with_context(|| format!("loading {}", path.display()))?
        }
        None => ArmConfig::from_yaml_str(crate::config::BUILTIN_ARM_YAML)
            .context(crate::config::BUILTIN_ARM_NAME)?,
    };
    let specs: Vec<DocSpec> = args
        .nodes
        .iter()
        .map(|&nodes| DocSpec {
            nodes,
            ..DocSpec::default()
        })
        .collect();
    let mut rows = Vec::with_capacity(specs.len());
    for spec in &specs {
        let mut ours = Vec::with_capacity(args.backend.len());
        for &backend in &args.backend {
            let t = time_ours(&config, spec, backend, args.repeat)?;
            if t.status != format!("{:?}", SolveStatus::Solved) {
                eprintln!("warning: N = {}: our solve ended {}", spec.nodes, t.status);
            }
            ours.push((backend, t));
        }
        rows.push(DocBenchRow {
            nodes: spec.nodes,
            ours,
            ipopt: None,
        });
    }
    if !args.no_ipopt {
        match ipopt_reference(args) {
            Ok((python, script)) => {
                // The script reads the arm from a file: the built-in one goes to a temp file.
                let config_path = match &args.config {
                    Some(path) => path.clone(),
                    None => {
                        let p = std::env::temp_dir()
                            .join(format!("rioc-bench-arm-{}.yaml", std::process::id()));
                        std::fs::write(&p, crate::config::BUILTIN_ARM_YAML)
                            .with_context(|| format!("writing {}", p.display()))?;
                        p
                    }
                };
                let timings = time_ipopt(args, (&python, &script), &config_path, &specs);
                if args.config.is_none() {
                    let _ = std::fs::remove_file(&config_path);
                }
                for (row, t) in rows.iter_mut().zip(timings?) {
                    row.ipopt = Some(t);
                }
            }
            Err(why) => eprintln!("note: IPOPT columns omitted: {why}"),
        }
    }
    print!("{}", format_table(&rows));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: DocBenchArgs,
    }

    fn parse(argv: &[&str]) -> Result<DocBenchArgs, clap::Error> {
        Cli::try_parse_from(std::iter::once("bench").chain(argv.iter().copied())).map(|c| c.args)
    }

    #[test]
    fn arguments_parse_and_bad_ones_are_rejected() {
        let a = parse(&[
            "--nodes",
            "25,50",
            "--backend",
            "banded,faer_ldlt",
            "--repeat",
            "3",
        ])
        .unwrap();
        assert_eq!(a.nodes, vec![25, 50]);
        assert_eq!(a.backend, vec![KktBackend::Banded, KktBackend::FaerLdlt]);
        let d = parse(&[]).unwrap();
        assert_eq!(d.nodes, vec![25, 50, 100, 200, 400]);
        assert_eq!(d.backend, vec![KktBackend::Auto]);
        let err = parse(&["--backend", "mumps"]).err().unwrap().to_string();
        assert!(err.contains("unknown KKT back end `mumps`"), "{err}");
        assert!(parse(&["--nodes", "x"]).is_err());
        for (argv, needle) in [
            (&["--nodes", "1", "--no-ipopt"][..], "at least 2"),
            (&["--repeat", "0", "--no-ipopt"][..], "--repeat"),
            (
                &["--config", "/nonexistent.yaml", "--no-ipopt"][..],
                "nonexistent",
            ),
        ] {
            let err = run(&parse(argv).unwrap()).unwrap_err();
            assert!(format!("{err:#}").contains(needle), "{argv:?}: {err:#}");
        }
    }

    #[test]
    fn our_side_solves_and_the_table_has_every_row() {
        let config = ArmConfig::load(Path::new("config/arm.yaml")).unwrap();
        let spec = DocSpec {
            nodes: 10,
            ..DocSpec::default()
        };
        let banded = time_ours(&config, &spec, KktBackend::Banded, 2).unwrap();
        let faer = time_ours(&config, &spec, KktBackend::FaerLdlt, 1).unwrap();
        assert_eq!(banded.status, "Solved");
        assert!(banded.iterations > 0 && banded.min_s <= banded.median_s);
        assert!((banded.objective - faer.objective).abs() <= 1e-8 * faer.objective.abs());
        let ipopt = SideTiming {
            status: "Solve_Succeeded".into(),
            iterations: 12,
            objective: banded.objective,
            median_s: 100.0 * banded.median_s,
            min_s: 100.0 * banded.min_s,
        };
        let rows = vec![DocBenchRow {
            nodes: 10,
            ours: vec![(KktBackend::Banded, banded), (KktBackend::FaerLdlt, faer)],
            ipopt: Some(ipopt),
        }];
        let table = format_table(&rows);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 3, "{table}");
        assert!(lines[0].contains("FaerLdlt ms"), "{table}");
        assert!(
            lines[2].starts_with("| 10 |") && lines[2].contains("100.0 (100.0)"),
            "{table}"
        );
    }

    #[test]
    fn a_missing_interpreter_is_a_clear_error() {
        let mut args = parse(&["--nodes", "2", "--repeat", "1"]).unwrap();
        args.python = Some(PathBuf::from("/nonexistent/python"));
        let err = run(&args).unwrap_err();
        assert!(format!("{err:#}").contains("--no-ipopt"), "{err:#}");
    }
}
