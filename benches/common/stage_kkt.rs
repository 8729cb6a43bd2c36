//! A synthetic multiple-shooting KKT matrix with the stage shape of the arm DOC (4 states
//! and 2 controls per stage, 4 dynamics rows per interval, 4 initial and 3 final rows),
//! for benches and tests that must not depend on the arm model. Shared by
//! `benches/kkt.rs` and `tests/kkt_banded.rs` through `#[path]`.

#![allow(dead_code)]

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rioc::kkt::KktMatrix;
use rioc::nlp::SparsityPattern;

/// Index layout of the synthetic problem with `stages` intervals.
#[derive(Debug, Clone, Copy)]
pub struct StageLayout {
    pub stages: usize,
}

impl StageLayout {
    /// First variable of node i: `[x_i (4), u_i (2)]` for i < N, `x_N (4)` last.
    pub fn var(&self, i: usize) -> usize {
        6 * i
    }
    pub fn n(&self) -> usize {
        6 * self.stages + 4
    }
    /// Constraint rows: initial (4), dynamics of interval i (4 each), final (3).
    pub fn init_row(&self) -> usize {
        0
    }
    pub fn dyn_row(&self, i: usize) -> usize {
        4 + 4 * i
    }
    pub fn final_row(&self) -> usize {
        4 + 4 * self.stages
    }
    pub fn m(&self) -> usize {
        4 * self.stages + 7
    }

    /// Stage-wise elimination order `x_0 u_0 init x_1 dyn_0 u_1 x_2 dyn_1 ... x_N dyn_{N-1}
    /// final`: every block of constraint rows follows the variables that carry its identity
    /// coefficient, so every prefix of eliminated rows has full row rank on the eliminated
    /// variables and no pivot collapses to `-delta_c` (ordering `dyn_i` before `x_{i+1}`
    /// would leave 2 of its 4 rows with only `u_i` to act on: two pivots near `-delta_c`
    /// per stage and `1/delta_c` fill).
    pub fn ordering(&self) -> Vec<usize> {
        let n = self.n();
        let rows = |start: usize, len: usize| (0..len).map(move |r| n + start + r);
        let mut ord = Vec::with_capacity(n + self.m());
        ord.extend(self.var(0)..self.var(0) + 6);
        ord.extend(rows(self.init_row(), 4));
        for i in 0..self.stages {
            let next = self.var(i + 1);
            ord.extend(next..next + 4);
            ord.extend(rows(self.dyn_row(i), 4));
            if i + 1 < self.stages {
                ord.extend(next + 4..next + 6);
            }
        }
        ord.extend(rows(self.final_row(), 3));
        ord
    }
}

/// Hessian and Jacobian patterns of the synthetic problem.
pub fn patterns(lay: StageLayout) -> (SparsityPattern, SparsityPattern) {
    let n = lay.n();
    let mut h = SparsityPattern::new(n, n);
    let mut j = SparsityPattern::new(lay.m(), n);
    for i in 0..=lay.stages {
        let v = lay.var(i);
        let len = if i < lay.stages { 6 } else { 4 };
        for r in 0..len {
            for c in 0..=r {
                h.push(v + r, v + c);
            }
        }
        if i < lay.stages {
            // Acceleration-like coupling of (q_i, dq_i) with dq_{i+1}.
            let w = lay.var(i + 1);
            for r in 2..4 {
                for c in 0..4 {
                    h.push(w + r, v + c);
                }
            }
            for r in 0..4 {
                let row = lay.dyn_row(i) + r;
                for c in 0..6 {
                    j.push(row, v + c);
                }
                j.push(row, w + r);
            }
        }
    }
    for r in 0..4 {
        j.push(lay.init_row() + r, r);
    }
    let last = lay.var(lay.stages);
    j.push(lay.final_row(), last + 2);
    j.push(lay.final_row() + 1, last + 3);
    j.push(lay.final_row() + 2, last);
    j.push(lay.final_row() + 2, last + 1);
    (h, j)
}

/// A quasi-definite KKT of the synthetic problem with random values (seeded): a diagonally
/// shifted Hessian, a random barrier diagonal and the given `delta_c`.
pub fn stage_kkt(stages: usize, seed: u64, delta_c: f64) -> (KktMatrix, Vec<usize>) {
    let lay = StageLayout { stages };
    let (h, j) = patterns(lay);
    let mut k = KktMatrix::new(&h, &j);
    let mut rng = StdRng::seed_from_u64(seed);
    let hv: Vec<f64> = (0..h.nnz())
        .map(|p| {
            if h.rows[p] == h.cols[p] {
                4.0 + rng.random::<f64>()
            } else {
                rng.random_range(-0.5..0.5)
            }
        })
        .collect();
    let jv: Vec<f64> = (0..j.nnz()).map(|_| rng.random_range(-1.0..1.0)).collect();
    let dx: Vec<f64> = (0..lay.n())
        .map(|_| 10f64.powf(rng.random_range(-3.0..2.0)))
        .collect();
    k.fill(&hv, &jv, &dx, delta_c);
    (k, lay.ordering())
}
