//! Hock-Schittkowski problems (W. Hock, K. Schittkowski, "Test Examples for Nonlinear
//! Programming Codes", 1981) with their published optima. Inequalities are written as
//! equalities with a bounded slack variable appended after the original variables.

use super::dense::{tri, DenseNlp, ScalarFn, VectorFn};

const INF: f64 = f64::INFINITY;

/// HS071: `min x1 x4 (x1 + x2 + x3) + x3` s.t. `x1 x2 x3 x4 >= 25`,
/// `x1^2 + x2^2 + x3^2 + x4^2 = radius2` (published: 40), `1 <= x <= 5`. Slack `s = x5 >= 25`.
pub fn hs071_with_radius(radius2: f64) -> DenseNlp {
    DenseNlp {
        name: "hs071",
        n: 5,
        m: 2,
        lower: vec![1.0, 1.0, 1.0, 1.0, 25.0],
        upper: vec![5.0, 5.0, 5.0, 5.0, INF],
        start: vec![1.0, 5.0, 5.0, 1.0, 25.0],
        objective: Box::new(|x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]),
        gradient: Box::new(|x, g| {
            g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
            g[1] = x[0] * x[3];
            g[2] = x[0] * x[3] + 1.0;
            g[3] = x[0] * (x[0] + x[1] + x[2]);
            g[4] = 0.0;
        }),
        constraints: Box::new(move |x, c| {
            c[0] = x[0] * x[1] * x[2] * x[3] - x[4];
            c[1] = x[..4].iter().map(|v| v * v).sum::<f64>() - radius2;
        }),
        jacobian: Box::new(|x, j| {
            j[0] = x[1] * x[2] * x[3];
            j[1] = x[0] * x[2] * x[3];
            j[2] = x[0] * x[1] * x[3];
            j[3] = x[0] * x[1] * x[2];
            j[4] = -1.0;
            for k in 0..4 {
                j[5 + k] = 2.0 * x[k];
            }
            j[9] = 0.0;
        }),
        hessian: Box::new(|x, s, l, h| {
            h[tri(0, 0)] = s * 2.0 * x[3];
            h[tri(1, 0)] = s * x[3] + l[0] * x[2] * x[3];
            h[tri(2, 0)] = s * x[3] + l[0] * x[1] * x[3];
            h[tri(2, 1)] = l[0] * x[0] * x[3];
            h[tri(3, 0)] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
            h[tri(3, 1)] = s * x[0] + l[0] * x[0] * x[2];
            h[tri(3, 2)] = s * x[0] + l[0] * x[0] * x[1];
            for k in 0..4 {
                h[tri(k, k)] += 2.0 * l[1];
            }
        }),
    }
}

pub fn hs071() -> DenseNlp {
    hs071_with_radius(40.0)
}

/// HS006: `min (1 - x1)^2` s.t. `10 (x2 - x1^2) = 0`.
pub fn hs006() -> DenseNlp {
    DenseNlp {
        name: "hs006",
        n: 2,
        m: 1,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        start: vec![-1.2, 1.0],
        objective: Box::new(|x| (1.0 - x[0]).powi(2)),
        gradient: Box::new(|x, g| {
            g[0] = -2.0 * (1.0 - x[0]);
            g[1] = 0.0;
        }),
        constraints: Box::new(|x, c| c[0] = 10.0 * (x[1] - x[0] * x[0])),
        jacobian: Box::new(|x, j| {
            j[0] = -20.0 * x[0];
            j[1] = 10.0;
        }),
        hessian: Box::new(|_, s, l, h| h[tri(0, 0)] = 2.0 * s - 20.0 * l[0]),
    }
}

/// HS007: `min ln(1 + x1^2) - x2` s.t. `(1 + x1^2)^2 + x2^2 - 4 = 0`.
pub fn hs007() -> DenseNlp {
    DenseNlp {
        name: "hs007",
        n: 2,
        m: 1,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        start: vec![2.0, 2.0],
        objective: Box::new(|x| (1.0 + x[0] * x[0]).ln() - x[1]),
        gradient: Box::new(|x, g| {
            g[0] = 2.0 * x[0] / (1.0 + x[0] * x[0]);
            g[1] = -1.0;
        }),
        constraints: Box::new(|x, c| c[0] = (1.0 + x[0] * x[0]).powi(2) + x[1] * x[1] - 4.0),
        jacobian: Box::new(|x, j| {
            j[0] = 4.0 * x[0] * (1.0 + x[0] * x[0]);
            j[1] = 2.0 * x[1];
        }),
        hessian: Box::new(|x, s, l, h| {
            let q = 1.0 + x[0] * x[0];
            h[tri(0, 0)] =
                s * 2.0 * (1.0 - x[0] * x[0]) / (q * q) + l[0] * (4.0 + 12.0 * x[0] * x[0]);
            h[tri(1, 1)] = 2.0 * l[0];
        }),
    }
}

fn rosenbrock_parts() -> (ScalarFn, VectorFn) {
    (
        Box::new(|x| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)),
        Box::new(|x, g| {
            g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
            g[1] = 200.0 * (x[1] - x[0] * x[0]);
        }),
    )
}

fn rosenbrock_hessian(x: &[f64], s: f64, h: &mut [f64]) {
    h[tri(0, 0)] = s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
    h[tri(1, 0)] = s * (-400.0 * x[0]);
    h[tri(1, 1)] = s * 200.0;
}

/// Unconstrained Rosenbrock from (-1.2, 1).
pub fn rosenbrock() -> DenseNlp {
    let (objective, gradient) = rosenbrock_parts();
    DenseNlp {
        name: "rosenbrock",
        n: 2,
        m: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        start: vec![-1.2, 1.0],
        objective,
        gradient,
        constraints: Box::new(|_, _| {}),
        jacobian: Box::new(|_, _| {}),
        hessian: Box::new(|x, s, _, h| rosenbrock_hessian(x, s, h)),
    }
}

/// HS001: Rosenbrock with the (inactive) bound `x2 >= -1.5`, from (-2, 1).
pub fn hs001() -> DenseNlp {
    let mut p = rosenbrock();
    p.name = "hs001";
    p.lower[1] = -1.5;
    p.start = vec![-2.0, 1.0];
    p
}

/// HS004: `min (x1 + 1)^3 / 3 + x2`, `x1 >= 1`, `x2 >= 0` (both bounds active).
pub fn hs004() -> DenseNlp {
    DenseNlp {
        name: "hs004",
        n: 2,
        m: 0,
        lower: vec![1.0, 0.0],
        upper: vec![INF; 2],
        start: vec![1.125, 0.125],
        objective: Box::new(|x| (x[0] + 1.0).powi(3) / 3.0 + x[1]),
        gradient: Box::new(|x, g| {
            g[0] = (x[0] + 1.0).powi(2);
            g[1] = 1.0;
        }),
        constraints: Box::new(|_, _| {}),
        jacobian: Box::new(|_, _| {}),
        hessian: Box::new(|x, s, _, h| h[tri(0, 0)] = s * 2.0 * (x[0] + 1.0)),
    }
}

/// HS038 (Colville 4): a bound-constrained quartic, `-10 <= x <= 10`.
pub fn hs038() -> DenseNlp {
    DenseNlp {
        name: "hs038",
        n: 4,
        m: 0,
        lower: vec![-10.0; 4],
        upper: vec![10.0; 4],
        start: vec![-3.0, -1.0, -3.0, -1.0],
        objective: Box::new(|x| {
            100.0 * (x[1] - x[0] * x[0]).powi(2)
                + (1.0 - x[0]).powi(2)
                + 90.0 * (x[3] - x[2] * x[2]).powi(2)
                + (1.0 - x[2]).powi(2)
                + 10.1 * ((x[1] - 1.0).powi(2) + (x[3] - 1.0).powi(2))
                + 19.8 * (x[1] - 1.0) * (x[3] - 1.0)
        }),
        gradient: Box::new(|x, g| {
            g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
            g[1] = 200.0 * (x[1] - x[0] * x[0]) + 20.2 * (x[1] - 1.0) + 19.8 * (x[3] - 1.0);
            g[2] = -360.0 * x[2] * (x[3] - x[2] * x[2]) - 2.0 * (1.0 - x[2]);
            g[3] = 180.0 * (x[3] - x[2] * x[2]) + 20.2 * (x[3] - 1.0) + 19.8 * (x[1] - 1.0);
        }),
        constraints: Box::new(|_, _| {}),
        jacobian: Box::new(|_, _| {}),
        hessian: Box::new(|x, s, _, h| {
            h[tri(0, 0)] = s * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
            h[tri(1, 0)] = s * (-400.0 * x[0]);
            h[tri(1, 1)] = s * 220.2;
            h[tri(2, 2)] = s * (1080.0 * x[2] * x[2] - 360.0 * x[3] + 2.0);
            h[tri(3, 2)] = s * (-360.0 * x[2]);
            h[tri(3, 3)] = s * 200.2;
            h[tri(3, 1)] = s * 19.8;
        }),
    }
}

/// HS021: `min 0.01 x1^2 + x2^2 - 100` s.t. `10 x1 - x2 - 10 >= 0` (inactive at the
/// optimum), `2 <= x1 <= 50` (active), `-50 <= x2 <= 50`. Slack `x3 >= 0`.
pub fn hs021() -> DenseNlp {
    DenseNlp {
        name: "hs021",
        n: 3,
        m: 1,
        lower: vec![2.0, -50.0, 0.0],
        upper: vec![50.0, 50.0, INF],
        start: vec![-1.0, -1.0, 0.0],
        objective: Box::new(|x| 0.01 * x[0] * x[0] + x[1] * x[1] - 100.0),
        gradient: Box::new(|x, g| {
            g[0] = 0.02 * x[0];
            g[1] = 2.0 * x[1];
            g[2] = 0.0;
        }),
        constraints: Box::new(|x, c| c[0] = 10.0 * x[0] - x[1] - 10.0 - x[2]),
        jacobian: Box::new(|_, j| j.copy_from_slice(&[10.0, -1.0, -1.0])),
        hessian: Box::new(|_, s, _, h| {
            h[tri(0, 0)] = 0.02 * s;
            h[tri(1, 1)] = 2.0 * s;
        }),
    }
}

/// HS035: a convex QP with the active inequality `x1 + x2 + 2 x3 <= 3`, `x >= 0`.
/// Slack `x4 >= 0`.
pub fn hs035() -> DenseNlp {
    DenseNlp {
        name: "hs035",
        n: 4,
        m: 1,
        lower: vec![0.0; 4],
        upper: vec![INF; 4],
        start: vec![0.5, 0.5, 0.5, 1.0],
        objective: Box::new(|x| {
            9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * x[0] * x[0]
                + 2.0 * x[1] * x[1]
                + x[2] * x[2]
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2]
        }),
        gradient: Box::new(|x, g| {
            g[0] = -8.0 + 4.0 * x[0] + 2.0 * x[1] + 2.0 * x[2];
            g[1] = -6.0 + 4.0 * x[1] + 2.0 * x[0];
            g[2] = -4.0 + 2.0 * x[2] + 2.0 * x[0];
            g[3] = 0.0;
        }),
        constraints: Box::new(|x, c| c[0] = x[0] + x[1] + 2.0 * x[2] + x[3] - 3.0),
        jacobian: Box::new(|_, j| j.copy_from_slice(&[1.0, 1.0, 2.0, 1.0])),
        hessian: Box::new(|_, s, _, h| {
            h[tri(0, 0)] = 4.0 * s;
            h[tri(1, 0)] = 2.0 * s;
            h[tri(1, 1)] = 4.0 * s;
            h[tri(2, 0)] = 2.0 * s;
            h[tri(2, 2)] = 2.0 * s;
        }),
    }
}

/// HS039: `min -x1` s.t. `x2 - x1^3 - x3^2 = 0`, `x1^2 - x2 - x4^2 = 0` (indefinite
/// Lagrangian Hessian along the way: exercises the inertia correction).
pub fn hs039() -> DenseNlp {
    DenseNlp {
        name: "hs039",
        n: 4,
        m: 2,
        lower: vec![-INF; 4],
        upper: vec![INF; 4],
        start: vec![2.0; 4],
        objective: Box::new(|x| -x[0]),
        gradient: Box::new(|_, g| g.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0])),
        constraints: Box::new(|x, c| {
            c[0] = x[1] - x[0].powi(3) - x[2] * x[2];
            c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
        }),
        jacobian: Box::new(|x, j| {
            j.copy_from_slice(&[
                -3.0 * x[0] * x[0],
                1.0,
                -2.0 * x[2],
                0.0,
                2.0 * x[0],
                -1.0,
                0.0,
                -2.0 * x[3],
            ]);
        }),
        hessian: Box::new(|x, _, l, h| {
            h[tri(0, 0)] = -6.0 * x[0] * l[0] + 2.0 * l[1];
            h[tri(2, 2)] = -2.0 * l[0];
            h[tri(3, 3)] = -2.0 * l[1];
        }),
    }
}
