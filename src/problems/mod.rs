//! A factory of small test problems implementing [`crate::nlp::Nlp`], shared by unit
//! tests, integration tests and benches: Hock-Schittkowski problems with published optima
//! and locally infeasible problems.

mod dense;
pub mod hs;
mod pendulum;

pub use dense::{tri, DenseNlp};
pub use pendulum::Pendulum;

const INF: f64 = f64::INFINITY;

/// A published optimum: objective value and the original variables (slacks excluded).
#[derive(Debug, Clone, PartialEq)]
pub struct KnownOptimum {
    pub objective: f64,
    pub x: Vec<f64>,
}

/// A problem with its optimum (`None` for infeasible problems).
pub struct TestProblem {
    pub problem: DenseNlp,
    pub optimum: Option<KnownOptimum>,
}

fn known(problem: DenseNlp, objective: f64, x: &[f64]) -> TestProblem {
    TestProblem {
        problem,
        optimum: Some(KnownOptimum {
            objective,
            x: x.to_vec(),
        }),
    }
}

/// The feasible problems with their published optima (Hock & Schittkowski 1981).
pub fn feasible() -> Vec<TestProblem> {
    let s3 = 3f64.sqrt();
    vec![
        known(
            hs::hs071(),
            17.0140173,
            &[1.0, 4.7429994, 3.8211503, 1.3794082],
        ),
        known(hs::hs006(), 0.0, &[1.0, 1.0]),
        known(hs::hs007(), -s3, &[0.0, s3]),
        known(hs::rosenbrock(), 0.0, &[1.0, 1.0]),
        known(hs::hs001(), 0.0, &[1.0, 1.0]),
        known(hs::hs004(), 8.0 / 3.0, &[1.0, 0.0]),
        known(hs::hs038(), 0.0, &[1.0; 4]),
        known(hs::hs021(), -99.96, &[2.0, 0.0]),
        known(hs::hs035(), 1.0 / 9.0, &[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]),
        known(hs::hs039(), -1.0, &[1.0, 1.0, 0.0, 0.0]),
    ]
}

/// Inconsistent linear equalities `x1 + x2 = 1`, `x1 + x2 = 3` (min `x1^2 + x2^2`); the
/// least-squares violation is stationary on `x1 + x2 = 2`.
pub fn infeasible_linear() -> DenseNlp {
    DenseNlp {
        name: "infeasible_linear",
        n: 2,
        m: 2,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        start: vec![0.0, 0.0],
        objective: Box::new(|x| x[0] * x[0] + x[1] * x[1]),
        gradient: Box::new(|x, g| {
            g[0] = 2.0 * x[0];
            g[1] = 2.0 * x[1];
        }),
        constraints: Box::new(|x, c| {
            c[0] = x[0] + x[1] - 1.0;
            c[1] = x[0] + x[1] - 3.0;
        }),
        jacobian: Box::new(|_, j| j.copy_from_slice(&[1.0, 1.0, 1.0, 1.0])),
        hessian: Box::new(|_, s, _, h| {
            h[tri(0, 0)] = 2.0 * s;
            h[tri(1, 1)] = 2.0 * s;
        }),
    }
}

/// `x1 + x2 = -1` with `x >= 0` (min `(x1-1)^2 + (x2-1)^2`): infeasible because of the
/// bounds; the violation is stationary at the vertex x = 0.
pub fn infeasible_bounds() -> DenseNlp {
    DenseNlp {
        name: "infeasible_bounds",
        n: 2,
        m: 1,
        lower: vec![0.0; 2],
        upper: vec![INF; 2],
        start: vec![1.0, 1.0],
        objective: Box::new(|x| (x[0] - 1.0).powi(2) + (x[1] - 1.0).powi(2)),
        gradient: Box::new(|x, g| {
            g[0] = 2.0 * (x[0] - 1.0);
            g[1] = 2.0 * (x[1] - 1.0);
        }),
        constraints: Box::new(|x, c| c[0] = x[0] + x[1] + 1.0),
        jacobian: Box::new(|_, j| j.copy_from_slice(&[1.0, 1.0])),
        hessian: Box::new(|_, s, _, h| {
            h[tri(0, 0)] = 2.0 * s;
            h[tri(1, 1)] = 2.0 * s;
        }),
    }
}

/// `x1^2 + x2^2 + 1 = 0` (min `x1 + x2`): nonlinear, no real solution; the violation is
/// stationary at the origin.
pub fn infeasible_circle() -> DenseNlp {
    DenseNlp {
        name: "infeasible_circle",
        n: 2,
        m: 1,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        start: vec![1.0, 0.5],
        objective: Box::new(|x| x[0] + x[1]),
        gradient: Box::new(|_, g| g.copy_from_slice(&[1.0, 1.0])),
        constraints: Box::new(|x, c| c[0] = x[0] * x[0] + x[1] * x[1] + 1.0),
        jacobian: Box::new(|x, j| {
            j[0] = 2.0 * x[0];
            j[1] = 2.0 * x[1];
        }),
        hessian: Box::new(|_, _, l, h| {
            h[tri(0, 0)] = 2.0 * l[0];
            h[tri(1, 1)] = 2.0 * l[0];
        }),
    }
}

/// The locally infeasible problems.
pub fn infeasible() -> Vec<DenseNlp> {
    vec![
        infeasible_linear(),
        infeasible_bounds(),
        infeasible_circle(),
    ]
}
