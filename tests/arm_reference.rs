//! Our DOC at optima computed by IPOPT on an independent CasADi transcription
//! (`tests/fixtures/arm_doc_ipopt.json`, see its `provenance`): same raw costs and objective,
//! feasible, and stationary with least-squares multipliers (no bound is active there).
//! This checks the problem statement itself, independently of our solver.

use nalgebra::{DMatrix, DVector};
use rioc::arm::{ArmConfig, ArmDoc, CostTerm, DocSpec};
use rioc::nlp::Nlp;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    spec: DocSpec,
    objective: f64,
    costs: BTreeMap<String, f64>,
    max_abs_bound_multiplier: f64,
    q: Vec<[f64; 2]>,
    dq: Vec<[f64; 2]>,
    tau: Vec<[f64; 2]>,
}

fn fixture() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/arm_doc_ipopt.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture exists");
    serde_json::from_str(&text).expect("fixture parses")
}

fn point(doc: &ArmDoc, case: &Case) -> Vec<f64> {
    let n = case.spec.nodes;
    assert_eq!(
        (case.q.len(), case.dq.len(), case.tau.len()),
        (n + 1, n + 1, n)
    );
    let mut x = vec![0.0; doc.num_variables()];
    for i in 0..=n {
        x[doc.q_index(i)..doc.q_index(i) + 2].copy_from_slice(&case.q[i]);
        x[doc.dq_index(i)..doc.dq_index(i) + 2].copy_from_slice(&case.dq[i]);
        if i < n {
            x[doc.tau_index(i)..doc.tau_index(i) + 2].copy_from_slice(&case.tau[i]);
        }
    }
    x
}

#[test]
fn ipopt_optima_are_optima_of_our_problem() {
    let config = ArmConfig::default();
    for case in fixture().cases {
        let doc = ArmDoc::new(&config, &case.spec).expect("valid case");
        let x = point(&doc, &case);
        let raw = doc.raw_costs(&x);
        for k in CostTerm::ALL {
            let theirs = case.costs[k.name()];
            let ours = raw[k.index()];
            assert!(
                (ours - theirs).abs() <= 1e-10 * theirs,
                "{k}: {ours} vs IPOPT {theirs}"
            );
        }
        let f = doc.eval_objective(&x);
        assert!(
            (f - case.objective).abs() <= 1e-10 * case.objective,
            "{f} vs {}",
            case.objective
        );

        let mut c = vec![0.0; doc.num_constraints()];
        doc.eval_constraints(&x, &mut c);
        let infeasibility = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(infeasibility < 1e-12, "max |c| = {infeasibility}");

        // Stationarity: grad f + J^T lambda = 0 for the least-squares lambda, since the
        // bound multipliers vanish at these optima.
        assert!(case.max_abs_bound_multiplier < 1e-9);
        let mut g = vec![0.0; x.len()];
        doc.eval_gradient(&x, &mut g);
        let p = doc.jacobian_pattern();
        let mut v = vec![0.0; p.nnz()];
        doc.eval_jacobian(&x, &mut v);
        let mut j = DMatrix::<f64>::zeros(p.nrows, p.ncols);
        for ((&r, &col), &a) in p.rows.iter().zip(&p.cols).zip(&v) {
            j[(r, col)] += a;
        }
        let g = DVector::from_vec(g);
        let lambda = (&j * j.transpose())
            .cholesky()
            .expect("J has full row rank")
            .solve(&(-(&j * &g)));
        let residual = (&g + j.transpose() * &lambda).amax();
        eprintln!(
            "N={} rest={}: stationarity residual {residual:.2e} (|grad f| {:.2e})",
            case.spec.nodes,
            case.spec.final_rest,
            g.amax()
        );
        assert!(
            residual < 1e-8 * g.amax(),
            "stationarity residual {residual}"
        );
    }
}
