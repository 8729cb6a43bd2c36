//! The arm DOC solved by our interior-point method: the default movement reaches the
//! spec's cost scales, and both stored IPOPT optima (`tests/fixtures/arm_doc_ipopt.json`,
//! from the independent CasADi transcription) are reproduced, with every KKT back end.

use std::collections::BTreeMap;

use rioc::arm::{ArmConfig, ArmDoc, CostTerm, DocSpec, NUM_COSTS};
use rioc::ipm::{IpmSettings, SolveStatus, Workspace};
use rioc::kkt::KktBackend;
use rioc::nlp::Nlp;
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    spec: DocSpec,
    objective: f64,
    costs: BTreeMap<String, f64>,
    q: Vec<[f64; 2]>,
}

fn fixture() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/arm_doc_ipopt.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture exists");
    serde_json::from_str(&text).expect("fixture parses")
}

fn solve(doc: &ArmDoc, backend: KktBackend) -> rioc::ipm::Solution {
    let settings = IpmSettings {
        kkt_backend: backend,
        ..IpmSettings::default()
    };
    let mut ws = Workspace::new(doc, &settings).expect("workspace");
    ws.solve(doc, None)
}

#[test]
fn default_doc_solves_to_the_spec_cost_scales() {
    let config = ArmConfig::default();
    let doc = ArmDoc::new(&config, &DocSpec::default()).expect("default DOC");
    let sol = solve(&doc, KktBackend::Auto);
    assert_eq!(sol.status, SolveStatus::Solved, "{}", sol.stats.message);
    let raw = doc.raw_costs(&sol.x);
    eprintln!(
        "default DOC: {} iterations, objective {:.10}",
        sol.stats.iterations, sol.stats.objective
    );
    for k in CostTerm::ALL {
        let scale = config.costs.get(k);
        let ratio = raw[k.index()] / scale;
        eprintln!(
            "  {:<20} raw {:.6}  scale {scale}  ratio {ratio:.4}",
            k.name(),
            raw[k.index()]
        );
        // The scales are the spec's 3-significant-digit roundings of these raw costs.
        assert!(
            (ratio - 1.0).abs() < 5e-3,
            "{k}: raw {} vs scale {scale}",
            raw[k.index()]
        );
    }
    // Then every normalised term is about 1 and the equal-weight objective about 1.
    let f = doc.eval_objective(&sol.x);
    assert!((f - 1.0).abs() < 2e-3, "objective {f}");
    let tr = doc.trajectory(&sol.x);
    let tip = doc.model().fingertip(tr.q[DocSpec::default().nodes]);
    assert!(
        (tip.x - 0.55).abs() < 1e-9,
        "the fingertip ends on the bar: {tip:?}"
    );
}

#[test]
fn ipopt_optima_are_reproduced_with_every_kkt_backend() {
    let config = ArmConfig::default();
    for case in fixture().cases {
        let doc = ArmDoc::new(&config, &case.spec).expect("valid case");
        for backend in [KktBackend::FaerLdlt, KktBackend::Banded, KktBackend::Auto] {
            let sol = solve(&doc, backend);
            let what = format!("N={} {backend:?}", case.spec.nodes);
            assert_eq!(
                sol.status,
                SolveStatus::Solved,
                "{what}: {}",
                sol.stats.message
            );
            let f = doc.eval_objective(&sol.x);
            let rel = (f - case.objective).abs() / case.objective;
            assert!(
                rel < 1e-8,
                "{what}: objective {f} vs IPOPT {}",
                case.objective
            );
            let raw = doc.raw_costs(&sol.x);
            for k in CostTerm::ALL {
                let theirs = case.costs[k.name()];
                assert!(
                    (raw[k.index()] - theirs).abs() < 1e-6 * theirs,
                    "{what}: {k} {} vs IPOPT {theirs}",
                    raw[k.index()]
                );
            }
            let tr = doc.trajectory(&sol.x);
            let q_diff =
                tr.q.iter()
                    .zip(&case.q)
                    .flat_map(|(a, b)| [(a[0] - b[0]).abs(), (a[1] - b[1]).abs()])
                    .fold(0.0f64, f64::max);
            assert!(q_diff < 1e-6, "{what}: joint angles differ by {q_diff} rad");
            eprintln!(
                "{what}: {} iterations, objective {rel:.1e} rel., q {q_diff:.1e} rad",
                sol.stats.iterations
            );
        }
    }
}

#[test]
fn warm_started_resolve_after_set_weights_matches_a_cold_solve() {
    let config = ArmConfig::default();
    let mut doc = ArmDoc::new(&config, &DocSpec::default()).expect("default DOC");
    let settings = IpmSettings::default();
    let mut ws = Workspace::new(&doc, &settings).expect("workspace");
    let first = ws.solve(&doc, None);
    assert_eq!(first.status, SolveStatus::Solved);
    let mut w = [0.1; NUM_COSTS];
    w[CostTerm::Torque.index()] = 0.4;
    doc.set_weights(w);
    let warm = rioc::ipm::WarmStart::from_solution(&first, Some(1e-4));
    let resolved = ws.solve(&doc, Some(&warm));
    assert_eq!(
        resolved.status,
        SolveStatus::Solved,
        "{}",
        resolved.stats.message
    );
    let fresh = ArmDoc::new(
        &config,
        &DocSpec {
            weights: w,
            ..DocSpec::default()
        },
    )
    .expect("DOC");
    let cold = solve(&fresh, KktBackend::Auto);
    assert_eq!(cold.status, SolveStatus::Solved);
    let diff = resolved
        .x
        .iter()
        .zip(&cold.x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max);
    eprintln!(
        "warm start: {} iterations (cold {}), max |x_warm - x_cold| {diff:.1e}",
        resolved.stats.iterations, cold.stats.iterations
    );
    assert!(diff < 1e-6, "warm and cold optima differ by {diff}");
    let f_warm = fresh.eval_objective(&resolved.x);
    let f_cold = fresh.eval_objective(&cold.x);
    assert!((f_warm - f_cold).abs() < 1e-9 * f_cold.abs());
    assert_eq!(doc.num_variables(), fresh.num_variables());
}
