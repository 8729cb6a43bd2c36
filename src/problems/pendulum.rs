//! A sparse multiple-shooting optimal control problem with the stage structure of the arm
//! DOC (a torque-limited pendulum moved between two rest positions), for sparse tests and
//! benchmarks of the IPM at realistic sizes.
//!
//! ```text
//!   min  dt sum_i u_i^2 + w_v dt sum_i v_i^2
//!   s.t. q_0 = q_start, v_0 = 0, q_N = q_end, v_N = 0,
//!        q_{i+1} = q_i + dt v_i,  v_{i+1} = v_i + dt (u_i - a sin q_i),   |u_i| <= u_max
//! ```
//!
//! Variables are stage-wise `(q_i, v_i, u_i)` for `i < N`, then `(q_N, v_N)`: n = 3N + 2,
//! m = 2N + 4.

use crate::nlp::{Nlp, SparsityPattern};

/// The pendulum transfer problem with `nodes` intervals.
#[derive(Debug, Clone)]
pub struct Pendulum {
    pub nodes: usize,
    pub duration: f64,
    /// Gravity over length, g/l.
    pub a: f64,
    pub q_start: f64,
    pub q_end: f64,
    pub u_max: f64,
    pub velocity_weight: f64,
    /// Whether [`Nlp::kkt_ordering`] returns the stage-wise order (else AMD is used).
    pub stage_ordering: bool,
}

impl Pendulum {
    /// A transfer from 0 to 2 rad in 3 s with `|u| <= 1`, which saturates the torque.
    pub fn new(nodes: usize) -> Self {
        Self {
            nodes,
            duration: 3.0,
            a: 1.0,
            q_start: 0.0,
            q_end: 2.0,
            u_max: 1.0,
            velocity_weight: 0.1,
            stage_ordering: false,
        }
    }

    fn dt(&self) -> f64 {
        self.duration / self.nodes as f64
    }

    fn q(i: usize) -> usize {
        3 * i
    }
    fn v(i: usize) -> usize {
        3 * i + 1
    }
    fn u(i: usize) -> usize {
        3 * i + 2
    }
}

impl Nlp for Pendulum {
    fn num_variables(&self) -> usize {
        3 * self.nodes + 2
    }

    fn num_constraints(&self) -> usize {
        2 * self.nodes + 4
    }

    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.iter_mut().for_each(|l| *l = f64::NEG_INFINITY);
        upper.iter_mut().for_each(|u| *u = f64::INFINITY);
        for i in 0..self.nodes {
            lower[Self::u(i)] = -self.u_max;
            upper[Self::u(i)] = self.u_max;
        }
    }

    fn initial_point(&self, x: &mut [f64]) {
        for i in 0..=self.nodes {
            let s = i as f64 / self.nodes as f64;
            x[Self::q(i)] = self.q_start + s * (self.q_end - self.q_start);
            x[Self::v(i)] = 0.0;
            if i < self.nodes {
                x[Self::u(i)] = 0.0;
            }
        }
    }

    fn eval_objective(&self, x: &[f64]) -> f64 {
        let dt = self.dt();
        let mut f = 0.0;
        for i in 0..=self.nodes {
            f += self.velocity_weight * dt * x[Self::v(i)].powi(2);
            if i < self.nodes {
                f += dt * x[Self::u(i)].powi(2);
            }
        }
        f
    }

    fn eval_gradient(&self, x: &[f64], grad: &mut [f64]) {
        let dt = self.dt();
        grad.iter_mut().for_each(|g| *g = 0.0);
        for i in 0..=self.nodes {
            grad[Self::v(i)] = 2.0 * self.velocity_weight * dt * x[Self::v(i)];
            if i < self.nodes {
                grad[Self::u(i)] = 2.0 * dt * x[Self::u(i)];
            }
        }
    }

    fn eval_constraints(&self, x: &[f64], c: &mut [f64]) {
        let (dt, n) = (self.dt(), self.nodes);
        c[0] = x[Self::q(0)] - self.q_start;
        c[1] = x[Self::v(0)];
        for i in 0..n {
            let (q, v, u) = (x[Self::q(i)], x[Self::v(i)], x[Self::u(i)]);
            c[2 + 2 * i] = x[Self::q(i + 1)] - q - dt * v;
            c[3 + 2 * i] = x[Self::v(i + 1)] - v - dt * (u - self.a * q.sin());
        }
        c[2 + 2 * n] = x[Self::q(n)] - self.q_end;
        c[3 + 2 * n] = x[Self::v(n)];
    }

    fn jacobian_pattern(&self) -> SparsityPattern {
        let n = self.nodes;
        let mut p = SparsityPattern::new(self.num_constraints(), self.num_variables());
        p.push(0, Self::q(0));
        p.push(1, Self::v(0));
        for i in 0..n {
            let (rq, rv) = (2 + 2 * i, 3 + 2 * i);
            p.push(rq, Self::q(i + 1));
            p.push(rq, Self::q(i));
            p.push(rq, Self::v(i));
            p.push(rv, Self::v(i + 1));
            p.push(rv, Self::v(i));
            p.push(rv, Self::u(i));
            p.push(rv, Self::q(i));
        }
        p.push(2 + 2 * n, Self::q(n));
        p.push(3 + 2 * n, Self::v(n));
        p
    }

    fn eval_jacobian(&self, x: &[f64], values: &mut [f64]) {
        let dt = self.dt();
        values[0] = 1.0;
        values[1] = 1.0;
        let mut k = 2;
        for i in 0..self.nodes {
            let q = x[Self::q(i)];
            values[k..k + 7].copy_from_slice(&[
                1.0,
                -1.0,
                -dt,
                1.0,
                -1.0,
                -dt,
                dt * self.a * q.cos(),
            ]);
            k += 7;
        }
        values[k] = 1.0;
        values[k + 1] = 1.0;
    }

    fn hessian_pattern(&self) -> SparsityPattern {
        let nv = self.num_variables();
        let mut p = SparsityPattern::new(nv, nv);
        for i in 0..=self.nodes {
            p.push(Self::v(i), Self::v(i));
            if i < self.nodes {
                p.push(Self::u(i), Self::u(i));
                p.push(Self::q(i), Self::q(i));
            }
        }
        p
    }

    fn eval_hessian(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        let dt = self.dt();
        let mut k = 0;
        for i in 0..=self.nodes {
            values[k] = obj_factor * 2.0 * self.velocity_weight * dt;
            k += 1;
            if i < self.nodes {
                values[k] = obj_factor * 2.0 * dt;
                values[k + 1] = -lambda[3 + 2 * i] * dt * self.a * x[Self::q(i)].sin();
                k += 2;
            }
        }
    }

    fn kkt_ordering(&self) -> Option<Vec<usize>> {
        if !self.stage_ordering {
            return None;
        }
        let (nv, n) = (self.num_variables(), self.nodes);
        let mut ord = Vec::with_capacity(nv + self.num_constraints());
        for i in 0..n {
            ord.extend([Self::q(i), Self::v(i), Self::u(i)]);
            if i == 0 {
                ord.extend([nv, nv + 1]);
            }
            ord.extend([nv + 2 + 2 * i, nv + 3 + 2 * i]);
        }
        ord.extend([Self::q(n), Self::v(n), nv + 2 + 2 * n, nv + 3 + 2 * n]);
        Some(ord)
    }
}
