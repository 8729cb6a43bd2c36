//! [`DenseNlp`]: a small NLP given by closures with dense derivative patterns, the
//! building block of the test-problem factory.

use crate::nlp::{Nlp, SparsityPattern};

pub(super) type ScalarFn = Box<dyn Fn(&[f64]) -> f64 + Send + Sync>;
pub(super) type VectorFn = Box<dyn Fn(&[f64], &mut [f64]) + Send + Sync>;
type HessFn = Box<dyn Fn(&[f64], f64, &[f64], &mut [f64]) + Send + Sync>;

/// A small NLP with dense derivatives: the Jacobian is stored row-major (m x n), the
/// Hessian as the row-major lower triangle (`(0,0), (1,0), (1,1), (2,0), ...`).
pub struct DenseNlp {
    pub name: &'static str,
    pub n: usize,
    pub m: usize,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub start: Vec<f64>,
    pub objective: ScalarFn,
    pub gradient: VectorFn,
    pub constraints: VectorFn,
    pub jacobian: VectorFn,
    /// `(x, obj_factor, lambda, out)`: `obj_factor hess f + sum lambda_i hess c_i`.
    pub hessian: HessFn,
}

/// Index of `(i, j)`, `i >= j`, in the row-major lower triangle.
pub fn tri(i: usize, j: usize) -> usize {
    debug_assert!(i >= j);
    i * (i + 1) / 2 + j
}

impl Nlp for DenseNlp {
    fn num_variables(&self) -> usize {
        self.n
    }
    fn num_constraints(&self) -> usize {
        self.m
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.lower);
        upper.copy_from_slice(&self.upper);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.start);
    }
    fn eval_objective(&self, x: &[f64]) -> f64 {
        (self.objective)(x)
    }
    fn eval_gradient(&self, x: &[f64], grad: &mut [f64]) {
        (self.gradient)(x, grad)
    }
    fn eval_constraints(&self, x: &[f64], c: &mut [f64]) {
        (self.constraints)(x, c)
    }
    fn jacobian_pattern(&self) -> SparsityPattern {
        let mut p = SparsityPattern::new(self.m, self.n);
        for r in 0..self.m {
            for c in 0..self.n {
                p.push(r, c);
            }
        }
        p
    }
    fn eval_jacobian(&self, x: &[f64], values: &mut [f64]) {
        (self.jacobian)(x, values)
    }
    fn hessian_pattern(&self) -> SparsityPattern {
        let mut p = SparsityPattern::new(self.n, self.n);
        for i in 0..self.n {
            for j in 0..=i {
                p.push(i, j);
            }
        }
        p
    }
    fn eval_hessian(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        values.iter_mut().for_each(|v| *v = 0.0);
        (self.hessian)(x, obj_factor, lambda, values)
    }
}
