//! How the DOC optimum moves with its start posture: `J0 = dq / dq_init`.
//!
//! The DOC starts exactly at the first observed posture (`q_0 = q_init`). When that posture
//! is one noisy sample, its error `e0` moves the whole reconstruction by about `J0 e0`, a
//! correlated term in every residual that the weights cannot absorb. At 0.3 deg of noise it
//! raises `sum r^2 / sigma^2` by a quarter on average and one noise-only movement in five
//! fails a 0.999 chi-square test on the raw residual (`tests/ioc_verdict.rs`). The verdict
//! therefore projects the residual off the span of `J0` as well as of `dq/dgamma`
//! ([`super::verdict::Absorbed::Directions`]).
//!
//! `J0` by forward differences: two DOC solves at the identified weights with one start
//! angle moved by [`STEP`], warm-started from the solution (cold if that fails).

use super::IocError;
use crate::arm::ArmDoc;
use crate::ipm::{IpmSettings, Solution, SolveStatus, WarmStart, Workspace};

/// Forward-difference step on a start angle, rad (0.057 deg: the scale of sensor noise,
/// far above the DOC's accuracy at `tol` 1e-10).
pub const STEP: f64 = 1e-3;

/// Rows `dq_{i,j} / dq_init`, node-major like the residuals (two rows per node, N + 1
/// nodes), for the DOC `doc` (at its current weights) whose optimum is `sol`.
pub fn start_jacobian(
    doc: &ArmDoc,
    sol: &Solution,
    ipm: &IpmSettings,
) -> Result<Vec<[f64; 2]>, IocError> {
    let nodes = doc.spec().nodes;
    let mut rows = vec![[0.0; 2]; 2 * (nodes + 1)];
    for c in [0usize, 1] {
        let mut spec = doc.spec().clone();
        spec.q_init[c] += STEP;
        spec.weights = doc.weights();
        let moved = ArmDoc::new(doc.config(), &spec)?;
        let mut ws = Workspace::new(&moved, ipm)?;
        let mut warm = WarmStart::from_solution(sol, Some(1e-6));
        warm.x[doc.q_index(0) + c] += STEP;
        let mut out = ws.solve(&moved, Some(&warm));
        if !solved(out.status) {
            out = ws.solve(&moved, None);
        }
        if !solved(out.status) {
            return Err(IocError::DocFailed {
                weights: spec.weights,
                status: out.status,
            });
        }
        for i in 0..=nodes {
            let p = doc.q_index(i);
            for j in 0..2 {
                rows[2 * i + j][c] = (out.x[p + j] - sol.x[p + j]) / STEP;
            }
        }
    }
    Ok(rows)
}

fn solved(status: SolveStatus) -> bool {
    matches!(status, SolveStatus::Solved | SolveStatus::Acceptable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{ArmConfig, DocSpec};

    #[test]
    fn start_jacobian_matches_central_differences() {
        let cfg = ArmConfig::default();
        let spec = DocSpec {
            nodes: 30,
            ..DocSpec::default()
        };
        let ipm = IpmSettings {
            tol: 1e-11,
            ..IpmSettings::default()
        };
        let doc = ArmDoc::new(&cfg, &spec).expect("doc");
        let sol = Workspace::new(&doc, &ipm).expect("ws").solve(&doc, None);
        assert!(solved(sol.status));
        let j0 = start_jacobian(&doc, &sol, &ipm).expect("J0");
        assert_eq!(j0.len(), 62);
        // Node 0 follows q_init exactly.
        assert!(
            (j0[0][0] - 1.0).abs() < 1e-6 && j0[0][1].abs() < 1e-6,
            "{:?}",
            j0[0]
        );
        assert!(
            (j0[1][1] - 1.0).abs() < 1e-6 && j0[1][0].abs() < 1e-6,
            "{:?}",
            j0[1]
        );
        // Independent check: central differences with half the step, cold solves.
        let h = 0.5 * STEP;
        let mut worst: f64 = 0.0;
        for c in [0usize, 1] {
            let solve_at = |d: f64| {
                let mut s = spec.clone();
                s.q_init[c] += d;
                let doc = ArmDoc::new(&cfg, &s).expect("doc");
                let out = Workspace::new(&doc, &ipm).expect("ws").solve(&doc, None);
                assert!(solved(out.status));
                out.x
            };
            let (xp, xm) = (solve_at(h), solve_at(-h));
            for i in 0..=30 {
                let p = doc.q_index(i);
                for j in 0..2 {
                    let fd = (xp[p + j] - xm[p + j]) / (2.0 * h);
                    worst = worst.max((fd - j0[2 * i + j][c]).abs());
                }
            }
        }
        // Forward differences: O(STEP) curvature error.
        assert!(worst < 5e-3, "worst |J0 - central| = {worst}");
        // The movement does depend on the start posture beyond node 0.
        assert!(j0[2 * 15][0].abs() > 0.05, "{:?}", j0[30]);
    }
}
