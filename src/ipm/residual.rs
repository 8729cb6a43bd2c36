//! Optimality measures: the (scaled) KKT error of the barrier problem and of the
//! original problem (`mu = 0`), as in IPOPT's termination test.

use super::workspace::{jac_t_times, norm_1, norm_inf, Workspace};

/// Residuals at the current point for one barrier parameter.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct KktErrors {
    /// Unscaled `||grad f + J^T lambda - z_l + z_u||_inf` (plus damping if requested).
    pub dual: f64,
    /// `||c||_inf`.
    pub primal: f64,
    /// `max |s z - mu|` over finite bounds.
    pub compl: f64,
    /// `max(dual / s_d, primal, compl / s_c)`.
    pub scaled: f64,
}

impl Workspace {
    /// Slack to the lower bound of variable `i` at `x`.
    #[inline]
    pub(super) fn slack_l(&self, x: &[f64], i: usize) -> f64 {
        x[i] - self.bounds.xl[i]
    }

    #[inline]
    pub(super) fn slack_u(&self, x: &[f64], i: usize) -> f64 {
        self.bounds.xu[i] - x[i]
    }

    /// KKT errors of the barrier problem with parameter `mu` at `cur` (with `damping`
    /// the one-sided bound damping term of the barrier gradient is included).
    pub(super) fn kkt_errors(&mut self, mu: f64, damping: bool) -> KktErrors {
        let n = self.n;
        jac_t_times(
            &self.jac_rows,
            &self.jac_cols,
            &self.cur.jac,
            &self.cur.lambda,
            &mut self.work_n,
        );
        let kd = if damping {
            self.settings.kappa_d * mu
        } else {
            0.0
        };
        let b = &self.bounds;
        let p = &self.cur;
        let mut dual = 0.0f64;
        let mut compl = 0.0f64;
        for i in 0..n {
            let mut r = p.grad[i] + self.work_n[i] - p.zl[i] + p.zu[i];
            if b.has_l[i] {
                compl = compl.max(((p.x[i] - b.xl[i]) * p.zl[i] - mu).abs());
                if !b.has_u[i] {
                    r += kd;
                }
            }
            if b.has_u[i] {
                compl = compl.max(((b.xu[i] - p.x[i]) * p.zu[i] - mu).abs());
                if !b.has_l[i] {
                    r -= kd;
                }
            }
            dual = dual.max(r.abs());
        }
        let primal = norm_inf(&p.c);
        let z1 = norm_1(&p.zl) + norm_1(&p.zu);
        let smax = self.settings.s_max;
        let nb = b.count;
        let s_d = if self.m + nb > 0 {
            (smax.max((norm_1(&p.lambda) + z1) / (self.m + nb) as f64)) / smax
        } else {
            1.0
        };
        let s_c = if nb > 0 {
            smax.max(z1 / nb as f64) / smax
        } else {
            1.0
        };
        let scaled = (dual / s_d).max(primal).max(compl / s_c);
        KktErrors {
            dual,
            primal,
            compl,
            scaled,
        }
    }
}
