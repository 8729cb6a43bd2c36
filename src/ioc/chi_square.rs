//! The chi-square distribution: CDF and quantile, for the within-noise test of
//! [`super::verdict`].
//!
//! ```text
//!   P(X <= x) = P(k/2, x/2),   P(a, y) = gamma(a, y) / Gamma(a)   (regularised lower
//!                                                                   incomplete gamma)
//! ```
//!
//! `P(a, y)` by its power series for `y < a + 1` and by the Legendre continued fraction of
//! `Q = 1 - P` (modified Lentz) otherwise, both to machine precision; `ln Gamma(k/2)`
//! exactly by the recursion `Gamma(a + 1) = a Gamma(a)` from `Gamma(1) = 1` and
//! `Gamma(1/2) = sqrt(pi)` (the degrees of freedom are integers here). The quantile is the
//! root of `CDF(x) = p` by bisection on a bracket, to relative 1e-14.

/// `ln Gamma(k / 2)` for `k >= 1`.
fn ln_gamma_half(k: usize) -> f64 {
    // a = k/2 down to 1 or 1/2 in unit steps.
    let (mut a, mut acc) = (k as f64 / 2.0, 0.0);
    while a > 1.0 {
        a -= 1.0;
        acc += a.ln();
    }
    if k % 2 == 1 {
        acc + 0.5 * std::f64::consts::PI.ln()
    } else {
        acc
    }
}

/// The regularised lower incomplete gamma function `P(a, y)`, `a = k/2`.
fn lower_regularized(k: usize, y: f64) -> f64 {
    if y <= 0.0 {
        return 0.0;
    }
    let a = k as f64 / 2.0;
    let log_prefactor = -y + a * y.ln() - ln_gamma_half(k);
    if y < a + 1.0 {
        // P = y^a e^-y / Gamma(a + 1) * sum_n y^n / ((a + 1) ... (a + n))
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= y / ap;
            sum += term;
            if term.abs() < sum.abs() * f64::EPSILON {
                break;
            }
        }
        (sum * log_prefactor.exp()).min(1.0)
    } else {
        // Q = y^a e^-y / Gamma(a) * 1 / (y + 1 - a - 1 (1 - a) / (y + 3 - a - ...)).
        let tiny = 1e-300;
        let mut b = y + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < f64::EPSILON {
                break;
            }
        }
        (1.0 - log_prefactor.exp() * h).max(0.0)
    }
}

/// `P(X <= x)` for `X` chi-square with `dof >= 1` degrees of freedom (NaN for `dof == 0`
/// or a NaN `x`).
pub fn cdf(x: f64, dof: usize) -> f64 {
    if dof == 0 || x.is_nan() {
        return f64::NAN;
    }
    if x == f64::INFINITY {
        return 1.0;
    }
    lower_regularized(dof, 0.5 * x)
}

/// The `p`-quantile of the chi-square distribution with `dof >= 1` degrees of freedom:
/// the `x` with `P(X <= x) = p`, for `0 < p < 1`. NaN for `dof == 0` or `p` outside (0, 1).
pub fn quantile(p: f64, dof: usize) -> f64 {
    if dof == 0 || !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0f64, dof as f64 + 10.0);
    while cdf(hi, dof) < p {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Printed chi-square tables (e.g. NIST/SEMATECH e-Handbook, section 1.3.6.7.4), upper-
    /// tail critical values to 3 decimals: (dof, p, quantile).
    const TABLE: [(usize, f64, f64); 16] = [
        (1, 0.999, 10.828),
        (2, 0.999, 13.816),
        (3, 0.999, 16.266),
        (4, 0.999, 18.467),
        (5, 0.999, 20.515),
        (10, 0.999, 29.588),
        (20, 0.999, 45.315),
        (30, 0.999, 59.703),
        (50, 0.999, 86.661),
        (100, 0.999, 149.449),
        (1, 0.95, 3.841),
        (10, 0.95, 18.307),
        (100, 0.95, 124.342),
        (10, 0.05, 3.940),
        (100, 0.05, 77.929),
        (1, 0.5, 0.455),
    ];

    #[test]
    fn quantiles_match_printed_tables() {
        for (dof, p, x) in TABLE {
            let q = quantile(p, dof);
            assert!((q - x).abs() <= 6e-4, "dof {dof} p {p}: {q} vs table {x}");
        }
    }

    #[test]
    fn cdf_matches_closed_forms() {
        // Even dof: P(X <= x) = 1 - e^{-x/2} sum_{j < k/2} (x/2)^j / j! (Poisson tail).
        for k in [2usize, 4, 10, 40, 94, 200] {
            for x in [
                0.01,
                0.7,
                3.0,
                k as f64 * 0.8,
                k as f64,
                k as f64 * 1.5,
                3.0 * k as f64,
            ] {
                let y: f64 = 0.5 * x;
                let (mut term, mut sum) = (1.0f64, 0.0f64);
                for j in 0..k / 2 {
                    if j > 0 {
                        term *= y / j as f64;
                    }
                    sum += term;
                }
                let exact = 1.0 - (-y).exp() * sum;
                let got = cdf(x, k);
                assert!(
                    (got - exact).abs() <= 1e-12 * exact.max(1e-3),
                    "k {k} x {x}: {got} vs {exact}"
                );
            }
        }
        // dof 2: the quantile is -2 ln(1 - p) exactly.
        for p in [1e-6f64, 0.05, 0.5, 0.75, 0.999] {
            let exact = -2.0 * (1.0 - p).ln();
            let q = quantile(p, 2);
            assert!(
                (q - exact).abs() <= 1e-12 * exact.max(1.0),
                "p {p}: {q} vs {exact}"
            );
        }
        // dof 1: P(X <= 1) = erf(1/sqrt 2) = 0.682689492137086 (the one-sigma mass).
        assert!((cdf(1.0, 1) - 0.682_689_492_137_086).abs() < 1e-14);
        assert!((cdf(9.0, 1) - 0.997_300_203_936_740).abs() < 1e-14);
    }

    #[test]
    fn edge_cases_are_nan_or_bounds() {
        assert!(quantile(0.999, 0).is_nan());
        assert!(quantile(0.0, 3).is_nan());
        assert!(quantile(1.0, 3).is_nan());
        assert!(quantile(f64::NAN, 3).is_nan());
        assert!(cdf(f64::NAN, 3).is_nan());
        assert_eq!(cdf(-1.0, 3), 0.0);
        assert_eq!(cdf(f64::INFINITY, 3), 1.0);
        // Large dof: the quantile stays near dof + z sqrt(2 dof).
        let q = quantile(0.999, 10_000);
        assert!(
            (q - (10_000.0 + 3.090 * 200.0f64.sqrt() * 10.0)).abs() < 30.0,
            "{q}"
        );
        assert!((cdf(q, 10_000) - 0.999).abs() < 1e-12);
    }
}
