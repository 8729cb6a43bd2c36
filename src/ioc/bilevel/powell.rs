//! Powell's conjugate-direction method (Powell 1964) on the capped simplex.
//!
//! The classical algorithm (as in scipy's `minimize(method="Powell", bounds=...)`): line
//! searches along a set of directions, starting with the coordinate axes; after each sweep
//! the overall displacement replaces the direction of largest decrease when Powell's test
//! says the new direction is worth it. Every line search is a bounded Brent minimisation
//! along the projected path `t -> P(x + t d)` (`P` the projection onto
//! `{gamma >= 0, sum gamma <= 1}`), started at the current point whose value is known: the
//! iterates never leave the feasible set, and a search that meets a face slides along it
//! instead of stopping there (coordinate searches would otherwise stall on the face
//! `sum gamma = 1`).

use super::{project_capped_simplex, Budgeted, Evaluation, SearchSettings, SearchStop, DIM};

/// Most evaluations of one line search.
const MAX_LINE_EVALUATIONS: usize = 60;

/// Runs Powell's method; returns why it stopped (budgets are recorded in `budgeted`).
pub(super) fn minimize<F>(
    budgeted: &mut Budgeted<'_, F>,
    start: &[f64; DIM],
    settings: &SearchSettings,
) -> SearchStop
where
    F: FnMut(&[f64; DIM]) -> Evaluation,
{
    let mut x = *start;
    let mut fx = match budgeted.eval(&x) {
        Some(f) if f.is_finite() => f,
        Some(_) => return SearchStop::Failed("objective not computable at the start".into()),
        None => return SearchStop::EvaluationLimit,
    };
    let mut dirs = [[0.0; DIM]; DIM];
    for (i, d) in dirs.iter_mut().enumerate() {
        d[i] = 1.0;
    }
    let mut iteration = 0usize;
    loop {
        iteration += 1;
        let (x_start, f_start) = (x, fx);
        let mut biggest = (0, 0.0);
        for (i, d) in dirs.iter().enumerate() {
            let before = fx;
            if line_search(budgeted, &mut x, &mut fx, d, settings.x_tol).is_none() {
                return SearchStop::EvaluationLimit;
            }
            if before - fx > biggest.1 {
                biggest = (i, before - fx);
            }
        }
        let decrease = f_start - fx;
        if 2.0 * decrease <= settings.f_tol * (f_start.abs() + fx.abs()) + f64::MIN_POSITIVE {
            return SearchStop::Converged(format!(
                "Powell: iteration {iteration} decreased F by {decrease:.1e} <= f_tol * F"
            ));
        }
        let moved = x
            .iter()
            .zip(&x_start)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if moved <= settings.x_tol {
            return SearchStop::Converged(format!(
                "Powell: iteration {iteration} moved gamma by {moved:.1e} <= x_tol"
            ));
        }
        // The sweep's displacement as a candidate direction; Powell's test on the
        // extrapolated point x + (x - x_start) (projected onto the feasible set).
        let mut d = [0.0; DIM];
        for k in 0..DIM {
            d[k] = x[k] - x_start[k];
        }
        let mut x_ext = x;
        for k in 0..DIM {
            x_ext[k] += d[k];
        }
        let Some(f_ext) = budgeted.eval(&x_ext) else {
            return SearchStop::EvaluationLimit;
        };
        if f_ext < f_start {
            let delta = biggest.1;
            let t = 2.0 * (f_start - 2.0 * fx + f_ext) * (f_start - fx - delta).powi(2)
                - delta * (f_start - f_ext).powi(2);
            if t < 0.0 {
                let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                let unit = d.map(|v| v / norm);
                if line_search(budgeted, &mut x, &mut fx, &unit, settings.x_tol).is_none() {
                    return SearchStop::EvaluationLimit;
                }
                dirs[biggest.0] = dirs[DIM - 1];
                dirs[DIM - 1] = unit;
            }
        }
        if budgeted.is_exhausted() {
            return SearchStop::EvaluationLimit;
        }
    }
}

/// Minimises `t -> F(P(x + t d))` for `t` in `[-1, 1]` (`d` a unit vector, `P` the
/// projection onto the feasible set, so the path slides along the faces it meets), from
/// `t = 0` where the value `fx` is known; moves `x` to the best point found when it
/// improves. `None` when a budget ran out.
fn line_search<F>(
    budgeted: &mut Budgeted<'_, F>,
    x: &mut [f64; DIM],
    fx: &mut f64,
    d: &[f64; DIM],
    x_tol: f64,
) -> Option<()>
where
    F: FnMut(&[f64; DIM]) -> Evaluation,
{
    let origin = *x;
    let point = |t: f64| {
        let mut p = origin;
        for k in 0..DIM {
            p[k] += t * d[k];
        }
        project_capped_simplex(&p)
    };
    // On each side the path either moves at once or never (for a convex set, if x + t v
    // projects to x for a small t > 0 then for every t > 0): search only the sides that
    // move, otherwise Brent's first step may land on the constant part, tie with F(x),
    // and never come back.
    let moves = |side: f64| {
        let p = point(side * 1e-6);
        p.iter().zip(&origin).any(|(a, b)| (a - b).abs() > 1e-12)
    };
    let lo = if moves(-1.0) { -1.0 } else { 0.0 };
    let hi = if moves(1.0) { 1.0 } else { 0.0 };
    if hi - lo <= x_tol {
        return Some(());
    }
    let (t, ft) = brent_bounded(|t| budgeted.eval(&point(t)), lo, hi, 0.0, *fx, x_tol)?;
    if ft < *fx {
        *x = point(t);
        *fx = ft;
    }
    Some(())
}

/// Bounded Brent minimisation of `f` on `[a, b]` from the interior point `x0` (value `f0`),
/// to the absolute accuracy `xatol` (golden sections and parabolic steps, as Brent 1973 and
/// scipy's `fminbound`). Returns the best point and value; `None` when `f` refuses.
fn brent_bounded(
    mut f: impl FnMut(f64) -> Option<f64>,
    mut a: f64,
    mut b: f64,
    x0: f64,
    f0: f64,
    xatol: f64,
) -> Option<(f64, f64)> {
    const GOLDEN: f64 = 0.381_966_011_250_105_1; // (3 - sqrt 5) / 2
    let sqrt_eps = f64::EPSILON.sqrt();
    let (mut xf, mut fx) = (x0, f0);
    let (mut nfc, mut fnfc) = (x0, f0);
    let (mut fulc, mut ffulc) = (x0, f0);
    let (mut rat, mut e) = (0.0_f64, 0.0_f64);
    let mut xm = 0.5 * (a + b);
    let mut tol1 = sqrt_eps * xf.abs() + xatol / 3.0;
    let mut tol2 = 2.0 * tol1;
    let mut evaluations = 0;
    let direction = |v: f64| if v >= 0.0 { 1.0 } else { -1.0 };
    while (xf - xm).abs() > tol2 - 0.5 * (b - a) && evaluations < MAX_LINE_EVALUATIONS {
        let mut golden = true;
        if e.abs() > tol1 {
            // Parabola through the three best points.
            let r = (xf - nfc) * (fx - ffulc);
            let q = (xf - fulc) * (fx - fnfc);
            let mut p = (xf - fulc) * q - (xf - nfc) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let e_prev = e;
            e = rat;
            if p.abs() < (0.5 * q * e_prev).abs() && p > q * (a - xf) && p < q * (b - xf) {
                golden = false;
                rat = p / q;
                let x = xf + rat;
                if x - a < tol2 || b - x < tol2 {
                    rat = tol1 * direction(xm - xf);
                }
            }
        }
        if golden {
            e = if xf >= xm { a - xf } else { b - xf };
            rat = GOLDEN * e;
        }
        let x = xf + direction(rat) * rat.abs().max(tol1);
        let fu = f(x)?;
        evaluations += 1;
        if fu <= fx {
            if x >= xf {
                a = xf;
            } else {
                b = xf;
            }
            (fulc, ffulc) = (nfc, fnfc);
            (nfc, fnfc) = (xf, fx);
            (xf, fx) = (x, fu);
        } else {
            if x < xf {
                a = x;
            } else {
                b = x;
            }
            if fu <= fnfc || nfc == xf {
                (fulc, ffulc) = (nfc, fnfc);
                (nfc, fnfc) = (x, fu);
            } else if fu <= ffulc || fulc == xf || fulc == nfc {
                (fulc, ffulc) = (x, fu);
            }
        }
        xm = 0.5 * (a + b);
        tol1 = sqrt_eps * xf.abs() + xatol / 3.0;
        tol2 = 2.0 * tol1;
    }
    Some((xf, fx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_minima_inside_and_at_the_bounds() {
        let mut calls = 0;
        let (x, fx) = brent_bounded(
            |t| {
                calls += 1;
                Some((t - 0.3).powi(2) + 1.0)
            },
            -1.0,
            2.0,
            0.0,
            1.09,
            1e-9,
        )
        .expect("no budget");
        assert!(
            (x - 0.3).abs() < 1e-8 && (fx - 1.0).abs() < 1e-15,
            "{x} {fx}"
        );
        // Brent confirms a minimum by shrinking the bracket around it: a parabola costs a
        // few interpolation steps plus that confirmation.
        assert!(calls <= 30, "{calls} evaluations for a parabola");
        // Minimum beyond the upper bound: ends next to it.
        let (x, _) = brent_bounded(|t| Some(-t), -1.0, 0.5, 0.0, 0.0, 1e-9).expect("no budget");
        assert!((x - 0.5).abs() < 1e-7, "{x}");
        // A non-quadratic (quartic) minimum, starting at the lower bound.
        let (x, _) = brent_bounded(
            |t| Some((t - 0.7).powi(4) + t),
            0.0,
            2.0,
            0.0,
            0.7f64.powi(4),
            1e-10,
        )
        .expect("no budget");
        let exact = 0.7 - 0.25f64.powf(1.0 / 3.0);
        assert!((x - exact).abs() < 1e-5, "{x} vs {exact}");
        assert!(brent_bounded(|_| None, 0.0, 1.0, 0.5, 0.0, 1e-9).is_none());
    }
}
