//! Starting point: bounds, the point pushed inside them, bound multipliers, and the
//! least-squares constraint multipliers (IPOPT's initialisation).

use super::workspace::{norm_inf, Workspace};
use super::{IpmError, WarmStart, INF_BOUND};
use crate::nlp::Nlp;

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), IpmError> {
    if got == expected {
        Ok(())
    } else {
        Err(IpmError::DimensionMismatch {
            what,
            got,
            expected,
        })
    }
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), IpmError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(IpmError::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

impl Workspace {
    /// Reads and checks the problem's bounds; relaxes them by `bound_relax_factor` and
    /// fixed variables by at least 1e-8 (relative) so that the interior is not empty.
    pub(super) fn load_bounds<P: Nlp + ?Sized>(&mut self, problem: &P) -> Result<(), IpmError> {
        let b = &mut self.bounds;
        problem.bounds(&mut b.orig_xl, &mut b.orig_xu);
        let relax = self.settings.bound_relax_factor;
        b.count = 0;
        for i in 0..self.n {
            let (l, u) = (b.orig_xl[i], b.orig_xu[i]);
            if l.is_nan() || u.is_nan() || l >= INF_BOUND || u <= -INF_BOUND || l > u {
                return Err(IpmError::InconsistentBounds {
                    index: i,
                    lower: l,
                    upper: u,
                });
            }
            b.has_l[i] = l > -INF_BOUND;
            b.has_u[i] = u < INF_BOUND;
            b.count += usize::from(b.has_l[i]) + usize::from(b.has_u[i]);
            let r = if b.has_l[i] && b.has_u[i] && u - l <= 1e-8 * l.abs().max(1.0) {
                relax.max(1e-8)
            } else {
                relax
            };
            b.xl[i] = if b.has_l[i] {
                l - r * l.abs().max(1.0)
            } else {
                f64::NEG_INFINITY
            };
            b.xu[i] = if b.has_u[i] {
                u + r * u.abs().max(1.0)
            } else {
                f64::INFINITY
            };
        }
        Ok(())
    }

    /// Sets `cur.x`, `cur.zl`, `cur.zu` and (when given) `cur.lambda` from the problem's
    /// initial point or the warm start. Returns the initial barrier parameter and whether
    /// `lambda` still needs the least-squares initialisation.
    pub(super) fn initial_point<P: Nlp + ?Sized>(
        &mut self,
        problem: &P,
        warm: Option<&WarmStart>,
    ) -> Result<(f64, bool), IpmError> {
        let (n, m) = (self.n, self.m);
        let st = &self.settings;
        let (push, frac, zpush) = match warm {
            Some(_) => (
                st.warm_start_bound_push,
                st.warm_start_bound_frac,
                st.warm_start_mult_bound_push,
            ),
            None => (st.bound_push, st.bound_frac, 0.0),
        };
        let mut mu = st.mu_init;
        let mut need_lambda = m > 0;
        let cur = &mut self.cur;
        match warm {
            Some(w) => {
                check_len("warm start x", w.x.len(), n)?;
                check_finite("warm start x", &w.x)?;
                cur.x.copy_from_slice(&w.x);
                if let Some(l) = &w.lambda {
                    check_len("warm start lambda", l.len(), m)?;
                    check_finite("warm start lambda", l)?;
                    cur.lambda.copy_from_slice(l);
                    need_lambda = false;
                }
                if let Some(mu0) = w.mu_init {
                    if !(mu0.is_finite() && mu0 > 0.0) {
                        return Err(IpmError::NonFinite {
                            what: "warm start mu_init (must be finite and > 0)",
                            index: 0,
                            value: mu0,
                        });
                    }
                    mu = mu0;
                }
            }
            None => {
                problem.initial_point(&mut cur.x);
                check_finite("initial point", &cur.x)?;
            }
        }
        let b = &self.bounds;
        for i in 0..n {
            let x = &mut cur.x[i];
            match (b.has_l[i], b.has_u[i]) {
                (true, true) => {
                    let (l, u) = (b.xl[i], b.xu[i]);
                    let pl = (push * l.abs().max(1.0)).min(frac * (u - l));
                    let pu = (push * u.abs().max(1.0)).min(frac * (u - l));
                    *x = x.max(l + pl).min(u - pu);
                }
                (true, false) => *x = x.max(b.xl[i] + push * b.xl[i].abs().max(1.0)),
                (false, true) => *x = x.min(b.xu[i] - push * b.xu[i].abs().max(1.0)),
                (false, false) => {}
            }
        }
        let init_z = |given: Option<&Vec<f64>>,
                      what: &'static str,
                      has: &[bool],
                      z: &mut [f64]|
         -> Result<(), IpmError> {
            if let Some(g) = given {
                check_len(what, g.len(), n)?;
                check_finite(what, g)?;
            }
            for i in 0..n {
                z[i] = match (has[i], given) {
                    (false, _) => 0.0,
                    (true, Some(g)) => g[i].max(zpush),
                    (true, None) => st.bound_mult_init_val,
                };
            }
            Ok(())
        };
        init_z(
            warm.and_then(|w| w.z_lower.as_ref()),
            "warm start z_lower",
            &b.has_l,
            &mut cur.zl,
        )?;
        init_z(
            warm.and_then(|w| w.z_upper.as_ref()),
            "warm start z_upper",
            &b.has_u,
            &mut cur.zu,
        )?;
        Ok((mu, need_lambda))
    }

    /// Constraint multipliers minimising `||grad f - z_l + z_u + J^T lambda||_2`, from
    /// `[I J^T; J 0] [w; lambda] = [-(grad f - z_l + z_u); 0]`; replaced by zero when
    /// larger than `constr_mult_init_max` or when the system is singular.
    pub(super) fn least_squares_multipliers(&mut self) {
        let (n, m) = (self.n, self.m);
        self.cur.lambda.iter_mut().for_each(|l| *l = 0.0);
        if m == 0 {
            return;
        }
        self.lin.diag.iter_mut().for_each(|d| *d = 1.0);
        let delta_c = self.settings.delta_c_bar;
        self.lin
            .kkt
            .fill(&self.hess_zero, &self.cur.jac, &self.lin.diag, delta_c);
        self.lin.factorizations += 1;
        match self.lin.solver.factor(&self.lin.kkt) {
            Ok(i) if i.positive == n && i.negative == m && i.zero == 0 => {}
            _ => return,
        }
        for i in 0..n {
            self.lin.rhs[i] = -(self.cur.grad[i] - self.cur.zl[i] + self.cur.zu[i]);
        }
        self.lin.rhs[n..].iter_mut().for_each(|r| *r = 0.0);
        if !self.refined_solve(false) {
            return;
        }
        let lam = &self.lin.sol[n..];
        if lam.iter().all(|v| v.is_finite()) && norm_inf(lam) <= self.settings.constr_mult_init_max
        {
            self.cur.lambda.copy_from_slice(lam);
        }
    }
}
