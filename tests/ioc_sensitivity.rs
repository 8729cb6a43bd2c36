//! The Riemannian Jacobian dx/dgamma: sparse KKT solve (fast path) vs the paper's dense
//! null-space formula vs central finite differences of re-solved DOCs, on several movements.

use rioc::arm::{ArmConfig, ArmDoc, DocSpec};
use rioc::ioc::{null_space_jacobian, weights_from_gamma, Sensitivity, NUM_GAMMA};
use rioc::ipm::{IpmSettings, Solution, SolveStatus, WarmStart, Workspace};
use rioc::nlp::Nlp;
use std::path::Path;

fn config() -> ArmConfig {
    ArmConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/arm.yaml"))
        .expect("config/arm.yaml loads")
}

fn tight() -> IpmSettings {
    IpmSettings {
        tol: 1e-10,
        ..IpmSettings::default()
    }
}

fn solved(sol: &Solution) -> bool {
    matches!(sol.status, SolveStatus::Solved)
}

fn warm(sol: &Solution, mu: f64) -> WarmStart {
    WarmStart {
        x: sol.x.clone(),
        lambda: Some(sol.lambda.clone()),
        z_lower: Some(sol.z_lower.clone()),
        z_upper: Some(sol.z_upper.clone()),
        mu_init: Some(mu),
    }
}

/// Relative Frobenius distance of two n x 6 column-major matrices.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let s: f64 = b.iter().map(|y| y * y).sum();
    (d / s).sqrt()
}

/// Largest relative error over the columns (each column is one dx/dgamma_k).
fn worst_column(a: &[f64], b: &[f64], n: usize) -> f64 {
    (0..NUM_GAMMA)
        .map(|k| rel(&a[k * n..(k + 1) * n], &b[k * n..(k + 1) * n]))
        .fold(0.0, f64::max)
}

struct Case {
    q_init: [f64; 2],
    bar_x: f64,
    duration: f64,
    nodes: usize,
    gamma: [f64; NUM_GAMMA],
}

fn check(cfg: &ArmConfig, case: &Case) {
    let spec = DocSpec {
        q_init: case.q_init,
        bar_x: case.bar_x,
        duration: case.duration,
        nodes: case.nodes,
        weights: weights_from_gamma(&case.gamma),
        final_rest: true,
    };
    let mut doc = ArmDoc::new(cfg, &spec).expect("valid DOC");
    let n = doc.num_variables();
    let settings = tight();
    let mut ws = Workspace::new(&doc, &settings).expect("workspace");
    let sol = ws.solve(&doc, None);
    assert!(solved(&sol), "DOC not solved: {:?}", sol.status);

    let lim = &cfg.limits;
    let active = (0..case.nodes)
        .filter(|&i| {
            let t = doc.tau_index(i);
            (0..2).any(|j| {
                let tau = sol.x[t + j];
                tau - lim.tau_min[j] < 1e-6 || lim.tau_max[j] - tau < 1e-6
            })
        })
        .count();
    let mut sens = Sensitivity::new(&doc, cfg, settings.kkt_backend).expect("sensitivity");
    let fast = sens.jacobian(&doc, &sol).expect("fast Jacobian");
    assert!(fast.second_order, "inertia {:?}", fast.inertia);
    assert!(
        fast.residual < 1e-12,
        "refinement residual {}",
        fast.residual
    );
    let dense = null_space_jacobian(&doc, cfg, &sol).expect("null-space Jacobian");
    let m = doc.num_constraints();
    assert_eq!(dense.constraint_rank, m, "LICQ");
    assert_eq!(dense.reduced_rank, n - m);

    // Central differences of re-solved DOCs, warm-started from the solution.
    let h = 1e-5;
    let mut fd = vec![0.0; n * NUM_GAMMA];
    for k in 0..NUM_GAMMA {
        let mut x = [vec![], vec![]];
        for (s, sign) in [1.0, -1.0].iter().enumerate() {
            let mut g = case.gamma;
            g[k] += sign * h;
            doc.set_weights(weights_from_gamma(&g));
            let p = ws.solve(&doc, Some(&warm(&sol, 1e-9)));
            assert!(
                solved(&p),
                "perturbed DOC ({k}, {sign}) not solved: {:?}",
                p.status
            );
            x[s] = p.x;
        }
        for j in 0..n {
            fd[k * n + j] = (x[0][j] - x[1][j]) / (2.0 * h);
        }
    }
    doc.set_weights(weights_from_gamma(&case.gamma));

    let fast_dense = worst_column(&fast.dx, &dense.dx, n);
    let fast_fd = worst_column(&fast.dx, &fd, n);
    let dense_fd = worst_column(&dense.dx, &fd, n);
    let sv = &dense.constraint_singular_values;
    let jac_sv = rioc::ioc::uncertainty::singular_values(&fast.dq);
    println!(
        "q_init {:?} bar {} N {} ({active} torque-bound nodes): |fast-dense| {fast_dense:.2e}, |fast-fd| {fast_fd:.2e}, \
         |dense-fd| {dense_fd:.2e}; sigma(J^T) in [{:.2e}, {:.2e}], cond(N^T M N) {:.2e}, \
         sigma(dq/dgamma) {:.3e} .. {:.3e}",
        case.q_init,
        case.bar_x,
        case.nodes,
        sv[sv.len() - 1],
        sv[0],
        dense.reduced_condition,
        jac_sv[0],
        jac_sv[NUM_GAMMA - 1],
    );
    // The dense formula is exact up to round-off amplified by cond(N^T M N), which is
    // ~1e11 when a bound is active (Sigma ~ z^2 / mu); the sparse path is not affected.
    let dense_tol = 1e-8f64.max(10.0 * f64::EPSILON * dense.reduced_condition);
    assert!(
        fast_dense < dense_tol,
        "fast vs null-space: {fast_dense:e} (tol {dense_tol:e})"
    );
    assert!(fast_fd < 1e-5, "fast vs finite differences: {fast_fd:e}");
    assert!(
        dense_fd < 1e-5f64.max(dense_tol),
        "null-space vs finite differences: {dense_fd:e}"
    );
    if active == 0 {
        assert!(
            dense.reduced_condition < 1e6,
            "cond {:e}",
            dense.reduced_condition
        );
    }
    // The q rows are the corresponding rows of dx; q_0 is fixed by its constraint.
    for k in 0..NUM_GAMMA {
        assert_eq!(fast.dq[2][k], fast.dx[k * n + doc.q_index(1)]);
    }
    assert!(fast.dq[0]
        .iter()
        .chain(&fast.dq[1])
        .all(|v| v.abs() < 1e-12));
}

#[test]
fn jacobian_matches_null_space_formula_and_finite_differences() {
    let cfg = config();
    let cases = [
        Case {
            q_init: [-1.4, 0.2],
            bar_x: 0.55,
            duration: 1.0,
            nodes: 20,
            gamma: [0.1, 0.15, 0.2, 0.1, 0.15, 0.1],
        },
        Case {
            q_init: [-1.0, 0.9],
            bar_x: 0.45,
            duration: 0.8,
            nodes: 25,
            gamma: [0.05, 0.3, 0.25, 0.05, 0.1, 0.15],
        },
        Case {
            q_init: [-0.5, 1.6],
            bar_x: 0.6,
            duration: 1.2,
            nodes: 30,
            gamma: [0.2, 0.05, 0.3, 0.15, 0.05, 0.05],
        },
    ];
    for case in &cases {
        check(&cfg, case);
    }
}

#[test]
fn jacobian_at_the_default_movement_with_fifty_nodes() {
    let cfg = config();
    check(
        &cfg,
        &Case {
            q_init: [-1.4, 0.2],
            bar_x: 0.55,
            duration: 1.0,
            nodes: 50,
            gamma: [1.0 / 7.0; NUM_GAMMA],
        },
    );
}

#[test]
fn jacobian_with_active_torque_bounds() {
    // Shoulder torque limited to +-4.5 N m (the free optimum needs about 5.7): the bound is
    // active on part of the movement and enters through the barrier diagonal.
    let mut cfg = config();
    cfg.limits.tau_min[0] = -4.5;
    cfg.limits.tau_max[0] = 4.5;
    check(
        &cfg,
        &Case {
            q_init: [-1.2, 0.6],
            bar_x: 0.5,
            duration: 1.0,
            nodes: 30,
            gamma: [0.0863, 0.0769, 0.1054, 0.2502, 0.0432, 0.0506],
        },
    );
}

/// dx/dq_init from the two extra columns of the same KKT solve against central
/// differences of DOCs re-solved at moved start postures; the gamma columns of the combined
/// solve equal the plain Jacobian.
fn check_start(cfg: &ArmConfig, case: &Case) {
    let spec = DocSpec {
        q_init: case.q_init,
        bar_x: case.bar_x,
        duration: case.duration,
        nodes: case.nodes,
        weights: weights_from_gamma(&case.gamma),
        final_rest: true,
    };
    let mut doc = ArmDoc::new(cfg, &spec).expect("valid DOC");
    let n = doc.num_variables();
    let settings = tight();
    let mut ws = Workspace::new(&doc, &settings).expect("workspace");
    let sol = ws.solve(&doc, None);
    assert!(solved(&sol), "DOC not solved: {:?}", sol.status);
    let mut sens = Sensitivity::new(&doc, cfg, settings.kkt_backend).expect("sensitivity");
    let plain = sens.jacobian(&doc, &sol).expect("Jacobian");
    let (jac, start) = sens
        .jacobian_with_start(&doc, &sol)
        .expect("Jacobian with start");
    assert!(jac.residual < 1e-12, "refinement residual {}", jac.residual);
    assert!(rel(&jac.dx, &plain.dx) < 1e-12);
    let h = 1e-5;
    let mut fd = vec![0.0; 2 * n];
    for j in 0..2 {
        let mut x = [vec![], vec![]];
        for (s, sign) in [1.0, -1.0].iter().enumerate() {
            let mut q = case.q_init;
            q[j] += sign * h;
            doc.set_q_init(q).expect("inside the limits");
            let p = ws.solve(&doc, Some(&warm(&sol, 1e-9)));
            assert!(solved(&p), "perturbed DOC ({j}, {sign}) not solved");
            x[s] = p.x;
        }
        for i in 0..n {
            fd[j * n + i] = (x[0][i] - x[1][i]) / (2.0 * h);
        }
    }
    doc.set_q_init(case.q_init).expect("inside the limits");
    let worst = (0..2)
        .map(|j| rel(&start.dx[j * n..(j + 1) * n], &fd[j * n..(j + 1) * n]))
        .fold(0.0, f64::max);
    println!(
        "q_init {:?} N {}: |dx/dq_init - fd| {worst:.2e}",
        case.q_init, case.nodes
    );
    assert!(worst < 1e-8, "dx/dq_init vs finite differences: {worst:e}");
    // Node 0 follows q_init exactly; the rows are those of dx.
    assert!((start.dq[0][0] - 1.0).abs() < 1e-12 && start.dq[0][1].abs() < 1e-12);
    assert!((start.dq[1][1] - 1.0).abs() < 1e-12 && start.dq[1][0].abs() < 1e-12);
    assert_eq!(start.dq[4][1], start.dx[n + doc.q_index(2)]);
    assert!(doc.set_q_init([f64::NAN, 0.0]).is_err());
    assert!(doc.set_q_init([100.0, 0.0]).is_err());
}

#[test]
fn start_posture_sensitivity_matches_finite_differences() {
    let mut cfg = config();
    for case in [
        Case {
            q_init: [-1.4, 0.2],
            bar_x: 0.55,
            duration: 1.0,
            nodes: 50,
            gamma: [0.1, 0.15, 0.2, 0.1, 0.15, 0.1],
        },
        Case {
            q_init: [-0.5, 1.6],
            bar_x: 0.6,
            duration: 1.2,
            nodes: 30,
            gamma: [0.2, 0.05, 0.3, 0.15, 0.05, 0.05],
        },
    ] {
        check_start(&cfg, &case);
    }
    // With an active torque bound (enters through the barrier diagonal).
    cfg.limits.tau_min[0] = -4.5;
    cfg.limits.tau_max[0] = 4.5;
    check_start(
        &cfg,
        &Case {
            q_init: [-1.2, 0.6],
            bar_x: 0.5,
            duration: 1.0,
            nodes: 30,
            gamma: [0.0863, 0.0769, 0.1054, 0.2502, 0.0432, 0.0506],
        },
    );
}
