//! Tail probabilities of the F and chi-square distributions (for the consistency test and
//! the benchmark's coverage), through the regularised incomplete beta and gamma functions.
//!
//! `P(F_{d1,d2} > f) = I_{d2/(d2 + d1 f)}(d2/2, d1/2)`; `I_x(a, b)` by the continued
//! fraction of Numerical Recipes (modified Lentz), `ln Gamma` by Lanczos (g = 7, n = 9).

/// `ln Gamma(x)` for `x > 0` (relative error about 1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the incomplete beta function.
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..1000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function `I_x(a, b)`, `a, b > 0`, `x` in [0, 1];
/// NaN otherwise.
pub fn beta_regularized(a: f64, b: f64, x: f64) -> f64 {
    if !(a > 0.0 && b > 0.0 && (0.0..=1.0).contains(&x)) {
        return f64::NAN;
    }
    if x == 0.0 || x == 1.0 {
        return x;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// `P(F > f)` for the F distribution with `d1`, `d2` degrees of freedom (1 for `f <= 0`).
pub fn f_survival(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || !(d1 > 0.0 && d2 > 0.0) {
        return f64::NAN;
    }
    if f <= 0.0 {
        return 1.0;
    }
    if f.is_infinite() {
        return 0.0;
    }
    beta_regularized(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f))
}

/// `P(chi^2_k > x)`, the limit `d2 -> infinity` of `P(F_{k, d2} > x / k)` (one chi-square
/// implementation in the crate: [`crate::ioc::chi_square`]).
pub fn chi2_survival(x: f64, k: usize) -> f64 {
    if x.is_nan() || k == 0 {
        return f64::NAN;
    }
    1.0 - crate::ioc::chi_square::cdf(x, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms_are_reproduced() {
        // Gamma at integers and half-integers.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        // I_x(a, 1) = x^a, I_x(1, b) = 1 - (1 - x)^b.
        for &x in &[0.01f64, 0.3, 0.7, 0.99] {
            assert!((beta_regularized(3.5, 1.0, x) - x.powf(3.5)).abs() < 1e-13);
            assert!((beta_regularized(1.0, 4.0, x) - (1.0 - (1.0 - x).powi(4))).abs() < 1e-13);
        }
        // F(2, d): P(F > f) = (1 + 2 f / d)^(-d / 2).
        for &(f, d) in &[(0.5f64, 10.0f64), (3.0, 94.0), (10.0, 7.0)] {
            let exact = (1.0 + 2.0 * f / d).powf(-d / 2.0);
            assert!((f_survival(f, 2.0, d) - exact).abs() < 1e-13 * exact.max(1e-3));
        }
        // chi^2_6: P(X > x) = e^{-x/2} (1 + x/2 + x^2/8); 12.5916 is its 95 % quantile.
        for &x in &[0.5f64, 5.0, 12.591_587_243_743_977, 40.0] {
            let exact = (-x / 2.0f64).exp() * (1.0 + x / 2.0 + x * x / 8.0);
            assert!((chi2_survival(x, 6) - exact).abs() < 1e-13, "{x}");
        }
        assert!((chi2_survival(12.591_587_243_743_977, 6) - 0.05).abs() < 1e-12);
        // F(6, d2) tends to chi^2_6 / 6.
        assert!((f_survival(2.0, 6.0, 1e7) - chi2_survival(12.0, 6)).abs() < 1e-5);
        // Symmetry: P(F_{a,b} > f) = 1 - P(F_{b,a} > 1/f).
        let (p, q) = (f_survival(1.7, 6.0, 94.0), f_survival(1.0 / 1.7, 94.0, 6.0));
        assert!((p + q - 1.0).abs() < 1e-13);
        assert!(f_survival(f64::NAN, 6.0, 94.0).is_nan());
        assert_eq!(f_survival(0.0, 6.0, 94.0), 1.0);
    }
}
