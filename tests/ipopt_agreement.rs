//! Our IPM on the arm DOC against an independent CasADi/IPOPT transcription of the spec
//! (tests/reference/arm_doc_ipopt.py, IPOPT tol 1e-10, no "acceptable" exit, exact bounds).
//!
//! Cases: start postures inside the joint limits, reachable bar positions, durations
//! 0.8-1.5 s, N in {30, 50, 100} and seeded random weights on the simplex, plus two cases with
//! active bounds (torque limit, elbow extension limit). Both solvers must report success and
//! agree: objective to 1e-6 relative, every joint angle to 1e-5 rad, raw costs to 1e-5
//! relative. A second test evaluates our DOC (crate::arm) at IPOPT's optimum, so that a
//! disagreement can be told apart: transcription or solver.
//! Needs the reference venv (see tests/common); it fails rather than skips without it.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::multi::Dirichlet;
use rand_distr::Distribution;
use rioc::arm::{ArmConfig, ArmDoc, CostTerm, DocSpec, NUM_COSTS};
use rioc::ipm::{IpmSettings, SolveStatus, Workspace};
use rioc::nlp::Nlp;
use serde::Deserialize;
use serde_json::json;

const CONFIG: &str = "config/arm.yaml";
const OBJECTIVE_RTOL: f64 = 1e-6;
const Q_ATOL: f64 = 1e-5;
const COST_RTOL: f64 = 1e-5;
/// Raw costs far below their scale (e.g. distance_to_bar when the start is on the bar) are
/// compared relative to this fraction of the scale instead of their own size.
const COST_FLOOR: f64 = 1e-3;
/// The reference's own feasibility (re-evaluated in numpy) must be this good.
const REF_FEASIBILITY: f64 = 1e-9;

/// One DOC case with a label for the table.
struct Case {
    label: &'static str,
    spec: DocSpec,
}

/// One case of the reference output (see tests/reference/arm_doc_ipopt.py).
#[derive(Deserialize)]
struct RefCase {
    status: String,
    success: bool,
    iterations: usize,
    objective: f64,
    costs: BTreeMap<String, f64>,
    q: Vec<[f64; 2]>,
    dq: Vec<[f64; 2]>,
    tau: Vec<[f64; 2]>,
    checks: BTreeMap<String, f64>,
}

#[derive(Deserialize)]
struct RefOutput {
    cases: Vec<RefCase>,
}

fn spec(q_init: [f64; 2], bar_x: f64, duration: f64, nodes: usize, weights: [f64; 7]) -> DocSpec {
    DocSpec {
        q_init,
        bar_x,
        duration,
        nodes,
        weights,
        final_rest: true,
    }
}

/// 15 seeded random cases: every start posture with every N, random bar, duration, weights.
fn random_cases() -> Vec<Case> {
    const POSTURES: [[f64; 2]; 5] = [
        [-1.4, 0.2],
        [-0.8, 0.6],
        [-1.1, 1.2],
        [0.0, 0.5],
        [0.3, 1.0],
    ];
    const NODES: [usize; 3] = [30, 50, 100];
    let mut rng = StdRng::seed_from_u64(0x5eed_2024);
    let simplex = Dirichlet::new(&[1.0; NUM_COSTS]).expect("valid Dirichlet parameters");
    (0..15)
        .map(|k| {
            let sample: Vec<f64> = simplex.sample(&mut rng);
            let mut weights = [0.0; NUM_COSTS];
            weights.copy_from_slice(&sample);
            // Dirichlet samples sum to 1 up to rounding; make it exact for the spec's check.
            let total: f64 = weights.iter().sum();
            weights.iter_mut().for_each(|w| *w /= total);
            let bar_x = rng.random_range(0.45..0.60);
            let duration = rng.random_range(0.8..1.5);
            Case {
                label: "random",
                spec: spec(POSTURES[k % 5], bar_x, duration, NODES[k % 3], weights),
            }
        })
        .collect()
}

/// Cases whose optimum sits on a bound, checked by running the reference beforehand.
fn active_bound_cases() -> Vec<Case> {
    let w = [0.1, 0.2, 0.2, 0.1, 0.1, 0.2, 0.1];
    vec![
        Case {
            // Fast movement: the shoulder torque saturates at tau_max = 30 N m.
            label: "tau limit",
            spec: spec([-1.4, 0.2], 0.6, 0.25, 50, w),
        },
        Case {
            // Far bar from a nearly straight arm: the elbow stays on q2 = q_min = 0.
            label: "q2 limit",
            spec: spec([0.3, 0.05], 0.69, 1.0, 30, w),
        },
    ]
}

/// Our solve of one case.
struct Ours {
    status: SolveStatus,
    iterations: usize,
    /// f(x) re-evaluated at the returned point.
    objective: f64,
    /// The objective in the solver's statistics.
    reported_objective: f64,
    q: Vec<[f64; 2]>,
    costs: [f64; NUM_COSTS],
}

fn solve_ours(config: &ArmConfig, spec: &DocSpec) -> Result<Ours> {
    let doc = ArmDoc::new(config, spec).context("building the arm DOC")?;
    let mut ws = Workspace::new(&doc, &IpmSettings::default()).context("IPM workspace")?;
    let sol = ws.solve(&doc, None);
    Ok(Ours {
        status: sol.status,
        iterations: sol.stats.iterations,
        objective: doc.eval_objective(&sol.x),
        reported_objective: sol.stats.objective,
        q: doc.trajectory(&sol.x).q,
        costs: doc.raw_costs(&sol.x),
    })
}

fn reference_request(config: &Path, cases: &[Case]) -> serde_json::Value {
    let cases: Vec<_> = cases
        .iter()
        .map(|c| {
            json!({
                "q_init": c.spec.q_init, "bar_x": c.spec.bar_x, "duration": c.spec.duration,
                "nodes": c.spec.nodes, "weights": c.spec.weights, "final_rest": c.spec.final_rest,
            })
        })
        .collect();
    json!({ "config": config.to_string_lossy(), "cases": cases, "tol": 1e-10 })
}

/// `value <= tol`, false for NaN (a NaN difference is a failure).
fn within(value: f64, tol: f64) -> bool {
    value <= tol
}

/// Compares one case; returns the table row and the list of violated checks.
fn compare(
    k: usize,
    case: &Case,
    ours: &Ours,
    reference: &RefCase,
    scales: &[f64; NUM_COSTS],
) -> (String, Vec<String>) {
    let mut failures = Vec::new();
    if ours.status != SolveStatus::Solved {
        failures.push(format!("ours: status {:?}", ours.status));
    }
    if !reference.success {
        failures.push(format!("IPOPT: status {}", reference.status));
    }
    let feasibility = reference.checks.values().fold(0.0_f64, |a, &b| a.max(b));
    if !within(feasibility, REF_FEASIBILITY) {
        failures.push(format!("IPOPT solution infeasible: {:?}", reference.checks));
    }
    let reported = (ours.reported_objective - ours.objective).abs() / ours.objective.abs();
    if !within(reported, 1e-12) {
        failures.push(format!(
            "ours: stats.objective {} but f(x) = {}",
            ours.reported_objective, ours.objective
        ));
    }
    let f_rel = (ours.objective - reference.objective).abs() / reference.objective.abs();
    if !within(f_rel, OBJECTIVE_RTOL) {
        failures.push(format!(
            "objective rel. diff {f_rel:.2e} > {OBJECTIVE_RTOL:.0e}"
        ));
    }
    let mut q_diff = f64::NAN;
    if ours.q.len() == reference.q.len() {
        q_diff = ours
            .q
            .iter()
            .zip(&reference.q)
            .flat_map(|(a, b)| [(a[0] - b[0]).abs(), (a[1] - b[1]).abs()])
            .fold(0.0, f64::max);
    } else {
        failures.push(format!(
            "q has {} nodes, IPOPT {}",
            ours.q.len(),
            reference.q.len()
        ));
    }
    if !within(q_diff, Q_ATOL) {
        failures.push(format!("max |q diff| {q_diff:.2e} rad > {Q_ATOL:.0e}"));
    }
    let mut cost_rel = 0.0_f64;
    for (j, term) in CostTerm::ALL.iter().enumerate() {
        let name = term.name();
        let Some(&theirs) = reference.costs.get(name) else {
            failures.push(format!("IPOPT output lacks cost {name}"));
            continue;
        };
        let rel = (ours.costs[j] - theirs).abs() / theirs.abs().max(COST_FLOOR * scales[j]);
        if !within(rel, COST_RTOL) {
            failures.push(format!(
                "{name}: ours {:.9e}, IPOPT {theirs:.9e} (rel {rel:.2e})",
                ours.costs[j]
            ));
        }
        cost_rel = cost_rel.max(rel);
    }
    let s = &case.spec;
    let row = format!(
        "{k:>2} {:<9} ({:>5.2},{:>5.2}) {:.3} {:.2} {:>3} | {:>15.10} {:>15.10} {f_rel:>8.1e} \
         {q_diff:>8.1e} {cost_rel:>8.1e} | {:>3} {:>3} | {}",
        case.label,
        s.q_init[0],
        s.q_init[1],
        s.bar_x,
        s.duration,
        s.nodes,
        ours.objective,
        reference.objective,
        ours.iterations,
        reference.iterations,
        if failures.is_empty() { "ok" } else { "FAIL" },
    );
    (row, failures)
}

#[test]
fn rust_ipm_matches_ipopt_on_the_arm_doc() -> Result<()> {
    let config_path = common::repo_path(CONFIG);
    let config = ArmConfig::load(&config_path).context("loading config/arm.yaml")?;
    let mut cases = random_cases();
    cases.extend(active_bound_cases());

    let output = common::run_reference(
        "tests/reference/arm_doc_ipopt.py",
        &reference_request(&config_path, &cases),
    );
    let output: RefOutput =
        serde_json::from_value(output).context("parsing the reference output")?;
    assert_eq!(
        output.cases.len(),
        cases.len(),
        "one reference result per case"
    );

    let mut table = vec![format!(
        "{:>2} {:<9} {:<13} {:<5} {:<4} {:>3} | {:>15} {:>15} {:>8} {:>8} {:>8} | {:>3} {:>3} |",
        "#",
        "case",
        "q_init",
        "bar_x",
        "tf",
        "N",
        "f ours",
        "f IPOPT",
        "f rel",
        "q diff",
        "cost rel",
        "it",
        "ipo"
    )];
    let mut failures = Vec::new();
    for (k, (case, reference)) in cases.iter().zip(&output.cases).enumerate() {
        let ours = solve_ours(&config, &case.spec).with_context(|| format!("case {k}"))?;
        let (row, fails) = compare(k, case, &ours, reference, &config.costs.0);
        table.push(row);
        failures.extend(fails.into_iter().map(|f| format!("case {k}: {f}")));
    }
    println!("{}", table.join("\n"));
    assert!(
        failures.is_empty(),
        "Rust IPM and IPOPT disagree:\n{}\n{}",
        failures.join("\n"),
        table.join("\n")
    );
    Ok(())
}

/// The IPOPT solution packed into our variable vector.
fn pack(doc: &ArmDoc, reference: &RefCase) -> Result<Vec<f64>> {
    let n = doc.spec().nodes;
    anyhow::ensure!(
        reference.q.len() == n + 1 && reference.dq.len() == n + 1 && reference.tau.len() == n,
        "reference trajectory has the wrong number of nodes"
    );
    let mut x = vec![0.0; doc.num_variables()];
    for i in 0..=n {
        x[doc.q_index(i)..doc.q_index(i) + 2].copy_from_slice(&reference.q[i]);
        x[doc.dq_index(i)..doc.dq_index(i) + 2].copy_from_slice(&reference.dq[i]);
        if i < n {
            x[doc.tau_index(i)..doc.tau_index(i) + 2].copy_from_slice(&reference.tau[i]);
        }
    }
    Ok(x)
}

/// Independent of the IPM: our DOC evaluated at IPOPT's optimum gives IPOPT's objective and
/// raw costs, and finds it feasible. A failure here points at the transcription (crate::arm)
/// or at the reference, a failure of the agreement test only at the solver.
#[test]
fn arm_doc_evaluates_the_ipopt_optimum_like_the_reference() -> Result<()> {
    let config_path = common::repo_path(CONFIG);
    let config = ArmConfig::load(&config_path).context("loading config/arm.yaml")?;
    let mut cases: Vec<Case> = random_cases().into_iter().take(3).collect();
    cases.extend(active_bound_cases());
    let output = common::run_reference(
        "tests/reference/arm_doc_ipopt.py",
        &reference_request(&config_path, &cases),
    );
    let output: RefOutput =
        serde_json::from_value(output).context("parsing the reference output")?;
    for (k, (case, reference)) in cases.iter().zip(&output.cases).enumerate() {
        assert!(reference.success, "case {k}: IPOPT {}", reference.status);
        let feasibility = reference.checks.values().fold(0.0_f64, |a, &b| a.max(b));
        assert!(
            feasibility <= REF_FEASIBILITY,
            "case {k}: IPOPT solution infeasible: {:?}",
            reference.checks
        );
        let doc = ArmDoc::new(&config, &case.spec)?;
        let x = pack(&doc, reference)?;
        let f = doc.eval_objective(&x);
        let f_rel = (f - reference.objective).abs() / reference.objective.abs();
        assert!(
            f_rel <= 1e-12,
            "case {k}: objective ours {f}, IPOPT {}",
            reference.objective
        );
        let raw = doc.raw_costs(&x);
        let mut cost_rel = 0.0_f64;
        for (j, term) in CostTerm::ALL.iter().enumerate() {
            let theirs = reference.costs[term.name()];
            let rel = (raw[j] - theirs).abs() / theirs.abs().max(1e-9 * config.costs.0[j]);
            cost_rel = cost_rel.max(rel);
            assert!(
                rel <= 1e-11,
                "case {k}: {}: ours {:.15e}, IPOPT {theirs:.15e}",
                term.name(),
                raw[j]
            );
        }
        let mut c = vec![0.0; doc.num_constraints()];
        doc.eval_constraints(&x, &mut c);
        let worst = c.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        println!(
            "case {k} ({}, N {}, IPOPT {} it): objective rel {f_rel:.1e}, \
             raw costs rel {cost_rel:.1e}, max |c| {worst:.1e}",
            case.label, case.spec.nodes, reference.iterations
        );
        assert!(
            worst <= 1e-12,
            "case {k}: constraint residual {worst:.2e} at the IPOPT optimum"
        );
        let (mut lower, mut upper) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        doc.bounds(&mut lower, &mut upper);
        for (i, &xi) in x.iter().enumerate() {
            assert!(
                lower[i] - 1e-12 <= xi && xi <= upper[i] + 1e-12,
                "case {k}: x[{i}] = {xi} outside our bounds [{}, {}]",
                lower[i],
                upper[i]
            );
        }
    }
    Ok(())
}

/// The reference checks itself against Euler-Lagrange dynamics and AD kinematics derived in
/// the script, a per-node loop of the cost table, and the spec's cost scales.
#[test]
fn ipopt_reference_passes_its_self_check() {
    let config = common::repo_path(CONFIG);
    let config = config.to_string_lossy();
    let out = common::run_script("tests/reference/self_check.py", &[&config], "");
    println!("{}", out.stdout);
    assert!(
        out.success,
        "reference self-check failed (exit {:?}):\n{}{}",
        out.code, out.stdout, out.stderr
    );
}

/// Bad requests get a clear error naming the field, not a traceback.
#[test]
fn ipopt_reference_rejects_bad_requests() {
    let config = common::repo_path(CONFIG);
    let base = json!({
        "q_init": [-1.4, 0.2], "bar_x": 0.55, "duration": 1.0, "nodes": 10,
        "weights": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    });
    let bad = [
        ("weights", json!([0.5, 0.5]), "cases[0].weights"),
        ("nodes", json!(1), "cases[0].nodes"),
        ("duration", json!(-1.0), "cases[0].duration"),
        ("q_init", json!("up"), "cases[0].q_init"),
    ];
    for (field, value, expected) in bad {
        let mut case = base.clone();
        case[field] = value;
        let request = json!({ "config": config.to_string_lossy(), "cases": [case] });
        let out = common::run_script(
            "tests/reference/arm_doc_ipopt.py",
            &[],
            &request.to_string(),
        );
        assert_eq!(out.code, Some(2), "bad {field}: stderr {}", out.stderr);
        assert!(
            out.stderr.contains(expected) && !out.stderr.contains("Traceback"),
            "bad {field}: expected an error naming {expected}, got {}",
            out.stderr
        );
    }
}
