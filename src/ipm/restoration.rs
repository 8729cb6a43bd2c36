//! A minimal feasibility restoration phase: a primal-dual barrier Levenberg-Marquardt
//! method (Newton with the exact Hessian of `||c||^2 / 2`, shifted for the right inertia,
//! Gauss-Newton as fallback) on
//!
//! ```text
//!   min_x 1/2 ||c(x)||^2 - mu_r sum ln(slacks)      (mu_r -> 0, bounds kept by the barrier)
//! ```
//!
//! Each step solves `[W + rho I + Sigma_r, J^T; J, -I] [dx; v] = [mu_r/s_l - mu_r/s_u; -c]`
//! with `W = sum_i c_i hess c_i`, i.e. `(J^T J + W + rho I + Sigma_r) dx = -(J^T c -
//! mu_r/s_l + mu_r/s_u)`, in the same KKT pattern. It returns to the main algorithm as soon
//! as the constraint violation is reduced and the main filter accepts the point, and
//! reports local infeasibility at a stationary point of `||c||^2` with `c != 0`.

use super::workspace::{all_finite, jac_t_times, norm_1, norm_inf, Workspace};
use crate::nlp::Nlp;
use std::time::Instant;

/// How the restoration phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RestorationOutcome {
    /// Back to the main algorithm at an acceptable, less infeasible point.
    Success,
    Infeasible,
    Failed(&'static str),
    MaxIterations,
    TimeLimit,
}

/// Steps shorter than this (relative) count as stalled.
const STALL_TOL: f64 = 10.0 * f64::EPSILON;
const STALL_ITERS: usize = 5;
const ARMIJO: f64 = 1e-4;
/// Filter resets allowed per solve when the restoration phase ends nearly feasible.
const MAX_FILTER_RESETS: usize = 5;
/// Bound multipliers above this after restoration are reset (IPOPT's default).
const BOUND_MULT_RESET: f64 = 1e3;

impl Workspace {
    /// Runs the restoration phase from `cur`; `iter` counts all iterations of the solve.
    pub(super) fn restoration<P: Nlp + ?Sized>(
        &mut self,
        problem: &P,
        mu: f64,
        iter: &mut usize,
        start: Instant,
    ) -> RestorationOutcome {
        let st = self.settings.clone();
        let n = self.n;
        self.phi_cache = None;
        let theta_start = norm_1(&self.cur.c);
        let phi_start = self.barrier_value(self.cur.f, &self.cur.x, mu);
        self.filter
            .augment(theta_start, phi_start, st.gamma_theta, st.gamma_phi);
        let mu_floor = st.mu_min.max(0.1 * st.tol).min(mu);
        let mut mu_r = mu;
        for i in 0..n {
            self.resto_zl[i] = if self.bounds.has_l[i] {
                mu / self.slack_l(&self.cur.x, i)
            } else {
                0.0
            };
            self.resto_zu[i] = if self.bounds.has_u[i] {
                mu / self.slack_u(&self.cur.x, i)
            } else {
                0.0
            };
        }
        let mut rho = mu.sqrt().clamp(1e-8, 1.0);
        let mut stalled = 0;
        loop {
            if *iter >= st.max_iter {
                return RestorationOutcome::MaxIterations;
            }
            if start.elapsed().as_secs_f64() > st.max_wall_time_s {
                return RestorationOutcome::TimeLimit;
            }
            // Optimality of the restoration problem; work_n = J^T c.
            jac_t_times(
                &self.jac_rows,
                &self.jac_cols,
                &self.cur.jac,
                &self.cur.c,
                &mut self.work_n,
            );
            let cnorm = norm_inf(&self.cur.c);
            let (stat, compl0) = self.resto_residuals();
            let stat = stat / cnorm.max(1.0);
            if mu_r <= mu_floor
                && stat.max(compl0) <= st.infeasibility_tol
                && cnorm > st.constr_viol_tol
            {
                return RestorationOutcome::Infeasible;
            }
            while mu_r > mu_floor && stat.max(self.resto_compl(mu_r)) <= st.kappa_eps * mu_r {
                mu_r = mu_floor.max((st.kappa_mu * mu_r).min(mu_r.powf(st.theta_mu)));
            }
            // Newton step on psi (exact Hessian J^T J + sum c_i hess c_i, shifted until the
            // inertia is right); Gauss-Newton if the Hessian is not usable.
            problem.eval_hessian(&self.cur.x, 0.0, &self.cur.c, &mut self.hess);
            let mut newton = all_finite(&self.hess);
            let mut shift = 0.0;
            loop {
                for i in 0..n {
                    let mut d = rho + shift;
                    if self.bounds.has_l[i] {
                        d += self.resto_zl[i] / self.slack_l(&self.cur.x, i);
                    }
                    if self.bounds.has_u[i] {
                        d += self.resto_zu[i] / self.slack_u(&self.cur.x, i);
                    }
                    self.lin.diag[i] = d;
                }
                let hess = if newton { &self.hess } else { &self.hess_zero };
                self.lin.kkt.fill(hess, &self.cur.jac, &self.lin.diag, 1.0);
                self.lin.factorizations += 1;
                match self.lin.solver.factor(&self.lin.kkt) {
                    Ok(i) if i.positive == n && i.negative == self.m && i.zero == 0 => break,
                    _ if newton => {
                        self.lin.inertia_corrections += 1;
                        shift = if shift == 0.0 { 1e-4 } else { 10.0 * shift };
                        if shift > 1e20 {
                            (newton, shift) = (false, 0.0);
                        }
                    }
                    _ => return RestorationOutcome::Failed("restoration KKT matrix is singular"),
                }
            }
            let mut dpsi = 0.0;
            for i in 0..n {
                let mut r = 0.0;
                if self.bounds.has_l[i] {
                    r += mu_r / self.slack_l(&self.cur.x, i);
                }
                if self.bounds.has_u[i] {
                    r -= mu_r / self.slack_u(&self.cur.x, i);
                }
                self.lin.rhs[i] = r;
                // Gradient of the restoration merit: J^T c - mu_r/s_l + mu_r/s_u.
                self.work_n[i] -= r;
            }
            for j in 0..self.m {
                self.lin.rhs[n + j] = -self.cur.c[j];
            }
            if !self.refined_solve(true) {
                return RestorationOutcome::Failed("restoration step is not finite");
            }
            self.dir.dx.copy_from_slice(&self.lin.sol[..n]);
            for i in 0..n {
                dpsi += self.work_n[i] * self.dir.dx[i];
            }
            self.resto_bound_steps(mu_r);
            let tau = st.tau_min.max(1.0 - mu_r);
            let alpha_max = self.max_step_primal(&self.dir.dx, tau);
            let alpha_z = self.resto_max_step_dual(tau);
            let psi = self.resto_merit(&self.cur.c, &self.cur.x, mu_r);
            let mut alpha = alpha_max;
            let accepted = loop {
                if alpha < 1e-12 {
                    break false;
                }
                for i in 0..n {
                    self.trial.x[i] = self.cur.x[i] + alpha * self.dir.dx[i];
                }
                self.counters.trial_evaluations += 1;
                problem.eval_constraints(&self.trial.x, &mut self.trial.c);
                let psi_t = self.resto_merit(&self.trial.c, &self.trial.x, mu_r);
                let tol = 10.0 * f64::EPSILON * psi.abs().max(1.0);
                if psi_t.is_finite() && psi_t - psi - ARMIJO * alpha * dpsi <= tol {
                    self.trial.f = problem.eval_objective(&self.trial.x);
                    problem.eval_jacobian(&self.trial.x, &mut self.trial.jac);
                    if self.trial.f.is_finite() && all_finite(&self.trial.jac) {
                        break true;
                    }
                }
                alpha *= 0.5;
            };
            if !accepted {
                return RestorationOutcome::Failed("restoration line search failed");
            }
            let step = alpha * norm_inf(&self.dir.dx);
            std::mem::swap(&mut self.cur.x, &mut self.trial.x);
            std::mem::swap(&mut self.cur.c, &mut self.trial.c);
            std::mem::swap(&mut self.cur.jac, &mut self.trial.jac);
            self.cur.f = self.trial.f;
            for i in 0..n {
                self.resto_zl[i] += alpha_z * self.dir.dzl[i];
                self.resto_zu[i] += alpha_z * self.dir.dzu[i];
            }
            self.resto_safeguard(mu_r);
            rho = if alpha == alpha_max {
                (rho * 0.3).max(1e-10)
            } else {
                (rho * 3.0).min(1e6)
            };
            *iter += 1;
            self.counters.restoration_iterations += 1;
            if st.print_level >= 2 {
                eprintln!(
                    "{:4}r {:13.6e} {:9.2e} {:9.2e} {:9.2e} {:9.2e} {:9.2e}",
                    iter, self.cur.f, cnorm, stat, mu_r, step, alpha
                );
            }
            stalled = if step <= STALL_TOL * (1.0 + norm_inf(&self.cur.x)) {
                stalled + 1
            } else {
                0
            };
            if stalled >= STALL_ITERS && mu_r <= mu_floor {
                return RestorationOutcome::Failed("restoration phase stalled");
            }
            let theta = norm_1(&self.cur.c);
            let phi = self.barrier_value(self.cur.f, &self.cur.x, mu);
            let reduced = theta <= st.kappa_resto * theta_start;
            let back = reduced && self.filter.acceptable(theta, phi);
            // Nearly feasible but blocked by old filter entries: reset the filter (a
            // limited number of times, as IPOPT), instead of wandering on the feasible set.
            let reset = reduced
                && (theta <= self.theta_min || norm_inf(&self.cur.c) <= 0.01 * st.tol)
                && self.counters.filter_resets < MAX_FILTER_RESETS;
            if back || reset {
                if !back {
                    self.filter.clear();
                    self.counters.filter_resets += 1;
                }
                return self.leave_restoration(problem, mu);
            }
        }
    }

    /// Back in the main algorithm: gradient, bound multipliers on the central path of the
    /// main barrier problem, or all `bound_mult_init_val` if that would make any of them
    /// larger than 1000 (IPOPT's `bound_mult_reset_threshold`), and least-squares constraint
    /// multipliers.
    fn leave_restoration<P: Nlp + ?Sized>(&mut self, problem: &P, mu: f64) -> RestorationOutcome {
        problem.eval_gradient(&self.cur.x, &mut self.cur.grad);
        if !all_finite(&self.cur.grad) {
            return RestorationOutcome::Failed("gradient not finite after restoration");
        }
        let mut largest = 0.0f64;
        for i in 0..self.n {
            if self.bounds.has_l[i] {
                self.cur.zl[i] = mu / self.slack_l(&self.cur.x, i);
                largest = largest.max(self.cur.zl[i]);
            }
            if self.bounds.has_u[i] {
                self.cur.zu[i] = mu / self.slack_u(&self.cur.x, i);
                largest = largest.max(self.cur.zu[i]);
            }
        }
        if largest > BOUND_MULT_RESET {
            let z0 = self.settings.bound_mult_init_val;
            for i in 0..self.n {
                if self.bounds.has_l[i] {
                    self.cur.zl[i] = z0;
                }
                if self.bounds.has_u[i] {
                    self.cur.zu[i] = z0;
                }
            }
            self.safeguard_bound_multipliers(mu);
        }
        self.least_squares_multipliers();
        RestorationOutcome::Success
    }

    /// `(||J^T c - z_l + z_u||_inf, max s z)` of the restoration problem (work_n = J^T c).
    fn resto_residuals(&self) -> (f64, f64) {
        let mut stat = 0.0f64;
        let mut compl = 0.0f64;
        for i in 0..self.n {
            stat = stat.max((self.work_n[i] - self.resto_zl[i] + self.resto_zu[i]).abs());
            if self.bounds.has_l[i] {
                compl = compl.max(self.slack_l(&self.cur.x, i) * self.resto_zl[i]);
            }
            if self.bounds.has_u[i] {
                compl = compl.max(self.slack_u(&self.cur.x, i) * self.resto_zu[i]);
            }
        }
        (stat, compl)
    }

    fn resto_compl(&self, mu_r: f64) -> f64 {
        let mut compl = 0.0f64;
        for i in 0..self.n {
            if self.bounds.has_l[i] {
                compl = compl.max((self.slack_l(&self.cur.x, i) * self.resto_zl[i] - mu_r).abs());
            }
            if self.bounds.has_u[i] {
                compl = compl.max((self.slack_u(&self.cur.x, i) * self.resto_zu[i] - mu_r).abs());
            }
        }
        compl
    }

    fn resto_merit(&self, c: &[f64], x: &[f64], mu_r: f64) -> f64 {
        let mut psi = 0.5 * c.iter().map(|v| v * v).sum::<f64>();
        for i in 0..self.n {
            for (has, s) in [
                (self.bounds.has_l[i], self.slack_l(x, i)),
                (self.bounds.has_u[i], self.slack_u(x, i)),
            ] {
                if has {
                    if s.is_nan() || s <= 0.0 {
                        return f64::INFINITY;
                    }
                    psi -= mu_r * s.ln();
                }
            }
        }
        psi
    }

    fn resto_bound_steps(&mut self, mu_r: f64) {
        for i in 0..self.n {
            let dx = self.dir.dx[i];
            self.dir.dzl[i] = if self.bounds.has_l[i] {
                let (s, z) = (self.slack_l(&self.cur.x, i), self.resto_zl[i]);
                (mu_r - z * s - z * dx) / s
            } else {
                0.0
            };
            self.dir.dzu[i] = if self.bounds.has_u[i] {
                let (s, z) = (self.slack_u(&self.cur.x, i), self.resto_zu[i]);
                (mu_r - z * s + z * dx) / s
            } else {
                0.0
            };
        }
    }

    fn resto_max_step_dual(&self, tau: f64) -> f64 {
        let mut alpha = 1.0f64;
        for i in 0..self.n {
            if self.dir.dzl[i] < 0.0 && self.bounds.has_l[i] {
                alpha = alpha.min(-tau * self.resto_zl[i] / self.dir.dzl[i]);
            }
            if self.dir.dzu[i] < 0.0 && self.bounds.has_u[i] {
                alpha = alpha.min(-tau * self.resto_zu[i] / self.dir.dzu[i]);
            }
        }
        alpha
    }

    fn resto_safeguard(&mut self, mu_r: f64) {
        let k = self.settings.kappa_sigma;
        for i in 0..self.n {
            if self.bounds.has_l[i] {
                let s = self.slack_l(&self.cur.x, i);
                self.resto_zl[i] = self.resto_zl[i].min(k * mu_r / s).max(mu_r / (k * s));
            }
            if self.bounds.has_u[i] {
                let s = self.slack_u(&self.cur.x, i);
                self.resto_zu[i] = self.resto_zu[i].min(k * mu_r / s).max(mu_r / (k * s));
            }
        }
    }
}
