//! The derivative-free search on objectives with known minima, for both optimisers.

use super::*;

fn dist(a: &[f64; DIM], b: &[f64; DIM]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

const BOTH: [Optimizer; 2] = [Optimizer::Powell, Optimizer::Cobyla];

#[test]
fn projection_is_feasible_and_idempotent() {
    let cases = [
        [0.1, 0.2, 0.1, 0.0, 0.05, 0.3],
        [-0.5, 0.2, 2.0, 0.1, 0.0, 0.3],
        [0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
        [-1.0; DIM],
    ];
    for g in cases {
        let p = project_capped_simplex(&g);
        assert!(p.iter().all(|&v| v >= 0.0));
        assert!(p.iter().sum::<f64>() <= 1.0 + 1e-12);
        assert!(dist(&p, &project_capped_simplex(&p)) < 1e-14);
    }
    assert_eq!(project_capped_simplex(&cases[0]), cases[0]);
    let p = project_capped_simplex(&cases[2]);
    assert!(p.iter().all(|&v| (v - 1.0 / 6.0).abs() < 1e-14));
    // (-0.5, 0.2, 2, 0.1, 0, 0.3) -> (0, 0, 1, 0, 0, 0): theta = 1 removes all but one.
    let p = project_capped_simplex(&cases[1]);
    assert!(dist(&p, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]) < 1e-14, "{p:?}");
    // (0.6, 0.6, 0, ...) -> (0.5, 0.5, 0, ...).
    let p = project_capped_simplex(&[0.6, 0.6, 0.0, 0.0, 0.0, 0.0]);
    assert!(dist(&p, &[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]) < 1e-14, "{p:?}");
}

#[test]
fn finds_the_interior_minimum_of_a_quadratic() {
    let target = [0.05, 0.2, 0.1, 0.15, 0.02, 0.3];
    for opt in BOTH {
        let f = |g: &[f64; DIM]| Evaluation::Value(dist(g, &target).powi(2) + 0.5);
        let settings = SearchSettings {
            f_tol: 1e-14,
            ..SearchSettings::default()
        };
        let r = search(opt, f, &[1.0 / 7.0; DIM], &settings);
        assert!(
            matches!(r.stop, SearchStop::Converged(_)),
            "{opt:?}: {:?}",
            r.stop
        );
        assert!(dist(&r.gamma, &target) < 1e-5, "{opt:?}: {:?}", r.gamma);
        assert!((r.objective - 0.5).abs() < 1e-9, "{opt:?}: {}", r.objective);
    }
}

#[test]
fn respects_bounds_and_the_sum_cap() {
    // Unconstrained minimum (0.4, 0.4, 0.4, -0.2, 0, 0); the objective is isotropic, so
    // the constrained minimum is its projection (1/3, 1/3, 1/3, 0, 0, 0).
    let target = [0.4, 0.4, 0.4, -0.2, 0.0, 0.0];
    let expected = [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0, 0.0, 0.0];
    for opt in BOTH {
        let mut infeasible = 0;
        let f = |g: &[f64; DIM]| {
            if g.iter().any(|&v| v < 0.0) || g.iter().sum::<f64>() > 1.0 + 1e-12 {
                infeasible += 1;
            }
            Evaluation::Value(dist(g, &target).powi(2))
        };
        let r = search(opt, f, &[1.0 / 7.0; DIM], &SearchSettings::default());
        assert_eq!(infeasible, 0, "{opt:?} evaluated infeasible points");
        assert!(dist(&r.gamma, &expected) < 1e-3, "{opt:?}: {:?}", r.gamma);
    }
}

/// An ill-conditioned quadratic like the identification objective near its minimum
/// (singular values of the Jacobian over four decades).
#[test]
fn powell_handles_ill_conditioning_better_than_cobyla() {
    let target = [0.05, 0.30, 0.05, 0.10, 0.10, 0.30];
    let scales = [4.0, 0.24, 0.066, 0.042, 0.0072, 0.00046];
    // Rotate so that the valleys are not along the axes: J = diag(scales) R.
    let angle = 0.7_f64;
    let (c, s) = (angle.cos(), angle.sin());
    let objective = |g: &[f64; DIM]| {
        let d: Vec<f64> = g.iter().zip(&target).map(|(a, b)| a - b).collect();
        let mut r = [0.0; DIM];
        for k in 0..DIM / 2 {
            r[2 * k] = c * d[2 * k] - s * d[2 * k + 1];
            r[2 * k + 1] = s * d[2 * k] + c * d[2 * k + 1];
        }
        Evaluation::Value(r.iter().zip(&scales).map(|(v, w)| (v * w).powi(2)).sum())
    };
    let settings = SearchSettings {
        max_evaluations: 3000,
        f_tol: 1e-12,
        x_tol: 1e-9,
        ..SearchSettings::default()
    };
    let start = [1.0 / 7.0; DIM];
    let f0 = match objective(&start) {
        Evaluation::Value(f) => f,
        other => panic!("{other:?}"),
    };
    let powell = search(Optimizer::Powell, objective, &start, &settings);
    let cobyla = search(Optimizer::Cobyla, objective, &start, &settings);
    println!(
        "start {f0:.3e}; Powell {:.3e} in {} ({:?}); COBYLA {:.3e} in {} ({:?})",
        powell.objective,
        powell.evaluations,
        powell.stop,
        cobyla.objective,
        cobyla.evaluations,
        cobyla.stop
    );
    assert!(
        powell.objective < 1e-12 * f0,
        "Powell reached {}",
        powell.objective
    );
    assert!(powell.evaluations < 3000);
    assert!(powell.objective < cobyla.objective);
}

#[test]
fn budgets_and_failures_are_reported() {
    for opt in BOTH {
        let f = |g: &[f64; DIM]| Evaluation::Value(dist(g, &[0.0; DIM]));
        let settings = SearchSettings {
            max_evaluations: 10,
            ..SearchSettings::default()
        };
        let r = search(opt, f, &[0.1; DIM], &settings);
        assert_eq!(r.stop, SearchStop::EvaluationLimit, "{opt:?}");
        assert_eq!(r.evaluations, 10, "{opt:?}");

        let mut calls = 0;
        let failing = |_: &[f64; DIM]| {
            calls += 1;
            Evaluation::Failed
        };
        let r = search(opt, failing, &[0.1; DIM], &settings);
        assert!(
            matches!(r.stop, SearchStop::Failed(_)),
            "{opt:?}: {:?}",
            r.stop
        );
        assert!(r.objective.is_infinite());
        assert!((1..=10).contains(&calls), "{opt:?}: {calls}");

        let slow = |g: &[f64; DIM]| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            Evaluation::Value(g[0])
        };
        let settings = SearchSettings {
            max_wall_time_s: 0.05,
            ..SearchSettings::default()
        };
        let r = search(opt, slow, &[0.1; DIM], &settings);
        assert_eq!(r.stop, SearchStop::TimeLimit, "{opt:?}");
        assert!(r.evaluations <= 4, "{opt:?}: {}", r.evaluations);

        let mut left = 7;
        let budgeted = |g: &[f64; DIM]| {
            if left == 0 {
                return Evaluation::OutOfBudget;
            }
            left -= 1;
            Evaluation::Value(dist(g, &[0.0; DIM]))
        };
        let r = search(opt, budgeted, &[0.1; DIM], &SearchSettings::default());
        assert_eq!(r.stop, SearchStop::EvaluationLimit, "{opt:?}");
        assert_eq!(r.evaluations, 7, "{opt:?}");
    }
}
