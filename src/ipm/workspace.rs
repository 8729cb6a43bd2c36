//! The solver's [`Workspace`]: every buffer of the iteration, sized once for one problem
//! structure, and the symbolic KKT analysis done once.

use super::filter::Filter;
use super::{IpmError, IpmSettings};
use crate::kkt::{make_solver, KktMatrix, KktSolver};
use crate::nlp::{Nlp, SparsityPattern};

/// A primal-dual point with the evaluations the algorithm needs there.
pub(super) struct Point {
    pub x: Vec<f64>,
    pub lambda: Vec<f64>,
    pub zl: Vec<f64>,
    pub zu: Vec<f64>,
    pub f: f64,
    pub grad: Vec<f64>,
    pub c: Vec<f64>,
    pub jac: Vec<f64>,
}

impl Point {
    fn new(n: usize, m: usize, jac_nnz: usize) -> Self {
        Self {
            x: vec![0.0; n],
            lambda: vec![0.0; m],
            zl: vec![0.0; n],
            zu: vec![0.0; n],
            f: 0.0,
            grad: vec![0.0; n],
            c: vec![0.0; m],
            jac: vec![0.0; jac_nnz],
        }
    }
}

/// Working bounds (possibly relaxed) and the original ones.
pub(super) struct Bounds {
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub orig_xl: Vec<f64>,
    pub orig_xu: Vec<f64>,
    pub has_l: Vec<bool>,
    pub has_u: Vec<bool>,
    /// Number of finite bounds (lower plus upper).
    pub count: usize,
}

/// A primal-dual search direction.
pub(super) struct Direction {
    pub dx: Vec<f64>,
    pub dl: Vec<f64>,
    pub dzl: Vec<f64>,
    pub dzu: Vec<f64>,
}

/// The KKT matrix, its factorisation and the vectors of the refined solves.
pub(super) struct Linear {
    pub kkt: KktMatrix,
    pub solver: Box<dyn KktSolver>,
    /// Diagonal added to the Hessian block (Sigma + delta_w), length n.
    pub diag: Vec<f64>,
    pub rhs: Vec<f64>,
    pub sol: Vec<f64>,
    pub res: Vec<f64>,
    pub corr: Vec<f64>,
    /// Last successful `delta_w` (0 if none was needed).
    pub delta_w_last: f64,
    pub delta_w: f64,
    pub delta_c: f64,
    pub factorizations: usize,
    pub inertia_corrections: usize,
    /// Triangular solves (one per right-hand side and refinement step).
    pub solves: usize,
}

/// Event counters of one solve.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Counters {
    pub soc_steps: usize,
    pub trial_evaluations: usize,
    pub restoration_iterations: usize,
    pub filter_resets: usize,
}

/// Solver state for one problem structure (dimensions and sparsity patterns fixed). Create
/// it once, then call [`Workspace::solve`] as often as needed (e.g. with changing problem
/// data and warm starts); iterations do not allocate.
pub struct Workspace {
    pub(super) settings: IpmSettings,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) jac_rows: Vec<usize>,
    pub(super) jac_cols: Vec<usize>,
    pub(super) bounds: Bounds,
    pub(super) cur: Point,
    pub(super) trial: Point,
    pub(super) hess: Vec<f64>,
    pub(super) hess_zero: Vec<f64>,
    pub(super) dir: Direction,
    pub(super) lin: Linear,
    pub(super) filter: Filter,
    /// Gradient of the barrier objective at the current point.
    pub(super) grad_phi: Vec<f64>,
    /// `J^T lambda` at `cur`.
    pub(super) jtl: Vec<f64>,
    /// Scratch of length n.
    pub(super) work_n: Vec<f64>,
    /// Constraint values of the second-order correction.
    pub(super) c_soc: Vec<f64>,
    /// x part of the Newton right-hand side, `-(grad phi + J^T lambda)`, reused by the
    /// second-order correction.
    pub(super) rhs_x: Vec<f64>,
    /// Bound multipliers of the restoration problem and their steps.
    pub(super) resto_zl: Vec<f64>,
    pub(super) resto_zu: Vec<f64>,
    /// Filter bounds `theta_min`, `theta_max` of the current solve.
    pub(super) theta_min: f64,
    pub(super) theta_max: f64,
    pub(super) counters: Counters,
    /// Barrier objective of `cur` for the given `mu`, from the accepted trial point.
    pub(super) phi_cache: Option<(f64, f64)>,
}

fn check_pattern(
    what: &'static str,
    p: &SparsityPattern,
    nrows: usize,
    ncols: usize,
) -> Result<(), IpmError> {
    if p.nrows != nrows {
        return Err(IpmError::DimensionMismatch {
            what,
            got: p.nrows,
            expected: nrows,
        });
    }
    if p.ncols != ncols {
        return Err(IpmError::DimensionMismatch {
            what,
            got: p.ncols,
            expected: ncols,
        });
    }
    if p.rows.len() != p.cols.len() {
        return Err(IpmError::DimensionMismatch {
            what,
            got: p.cols.len(),
            expected: p.rows.len(),
        });
    }
    for (entry, (&row, &col)) in p.rows.iter().zip(&p.cols).enumerate() {
        if row >= nrows || col >= ncols {
            return Err(IpmError::PatternOutOfRange {
                what,
                entry,
                row,
                col,
                nrows,
                ncols,
            });
        }
    }
    Ok(())
}

impl Workspace {
    /// Validates the settings and the problem's patterns, builds the KKT pattern and runs
    /// the symbolic analysis (with the problem's ordering when it has one).
    pub fn new<P: Nlp + ?Sized>(problem: &P, settings: &IpmSettings) -> Result<Self, IpmError> {
        settings.validate()?;
        let n = problem.num_variables();
        let m = problem.num_constraints();
        if n == 0 {
            return Err(IpmError::DimensionMismatch {
                what: "number of variables (at least 1)",
                got: 0,
                expected: 1,
            });
        }
        let jp = problem.jacobian_pattern();
        let hp = problem.hessian_pattern();
        check_pattern("Jacobian pattern", &jp, m, n)?;
        check_pattern("Hessian pattern", &hp, n, n)?;
        let ordering = problem.kkt_ordering();
        if let Some(ord) = &ordering {
            if ord.len() != n + m {
                return Err(IpmError::DimensionMismatch {
                    what: "KKT ordering",
                    got: ord.len(),
                    expected: n + m,
                });
            }
        }
        let kkt = KktMatrix::new(&hp, &jp);
        let mut solver = make_solver(settings.kkt_backend, ordering.is_some());
        solver.analyze(&kkt, ordering.as_deref())?;
        let dim = n + m;
        let jnnz = jp.nnz();
        Ok(Self {
            settings: settings.clone(),
            n,
            m,
            jac_rows: jp.rows,
            jac_cols: jp.cols,
            bounds: Bounds {
                xl: vec![0.0; n],
                xu: vec![0.0; n],
                orig_xl: vec![0.0; n],
                orig_xu: vec![0.0; n],
                has_l: vec![false; n],
                has_u: vec![false; n],
                count: 0,
            },
            cur: Point::new(n, m, jnnz),
            trial: Point::new(n, m, jnnz),
            hess: vec![0.0; hp.rows.len()],
            hess_zero: vec![0.0; hp.rows.len()],
            dir: Direction {
                dx: vec![0.0; n],
                dl: vec![0.0; m],
                dzl: vec![0.0; n],
                dzu: vec![0.0; n],
            },
            lin: Linear {
                kkt,
                solver,
                diag: vec![0.0; n],
                rhs: vec![0.0; dim],
                sol: vec![0.0; dim],
                res: vec![0.0; dim],
                corr: vec![0.0; dim],
                delta_w_last: 0.0,
                delta_w: 0.0,
                delta_c: 0.0,
                factorizations: 0,
                inertia_corrections: 0,
                solves: 0,
            },
            filter: Filter::with_capacity(256),
            grad_phi: vec![0.0; n],
            jtl: vec![0.0; n],
            work_n: vec![0.0; n],
            c_soc: vec![0.0; m],
            rhs_x: vec![0.0; n],
            theta_min: 0.0,
            theta_max: 0.0,
            counters: Counters::default(),
            phi_cache: None,
            resto_zl: vec![0.0; n],
            resto_zu: vec![0.0; n],
        })
    }

    /// Number of variables n of the problem structure.
    pub fn num_variables(&self) -> usize {
        self.n
    }

    /// Number of equality constraints m of the problem structure.
    pub fn num_constraints(&self) -> usize {
        self.m
    }

    /// The settings this workspace solves with.
    pub fn settings(&self) -> &IpmSettings {
        &self.settings
    }

    /// Replaces the settings (validated); the KKT back end stays the one chosen at
    /// construction.
    pub fn set_settings(&mut self, settings: &IpmSettings) -> Result<(), IpmError> {
        settings.validate()?;
        self.settings = settings.clone();
        Ok(())
    }
}

/// `out = J^T v` for a Jacobian in triplet form.
pub(super) fn jac_t_times(
    rows: &[usize],
    cols: &[usize],
    vals: &[f64],
    v: &[f64],
    out: &mut [f64],
) {
    out.iter_mut().for_each(|o| *o = 0.0);
    for ((&r, &c), &a) in rows.iter().zip(cols).zip(vals) {
        out[c] += a * v[r];
    }
}

pub(super) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

pub(super) fn norm_1(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).sum()
}

pub(super) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}
