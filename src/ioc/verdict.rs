//! The fit verdict of one identified movement: is the residual noise, and does the model
//! explain the movement?
//!
//! With `n` residuals `r` (joint angles, the nodes that carry information), `p` free
//! parameters and the noise standard deviation `sigma_j` of each joint (floored at
//! `noise_floor_deg`, so that noise-free data stays testable), `r_w = r / sigma_j`:
//!
//! ```text
//!   chi2 = |r_w|^2 = sum r^2 / sigma_j^2       (= n RMSE^2 / sigma^2 for equal sigmas)
//!   within_noise  <=>  chi2 <= chi2_{noise_level}(n - p)
//!   fit_ratio = RMSE / sigma_rms,              sigma_rms^2 = mean_j sigma_j^2
//!   noise_bound = RMSE sqrt(chi2_{noise_level}(n - p) / chi2)   (the RMSE at which this
//!                 residual, scaled, meets the bound; sigma_rms sqrt(bound / n) for equal
//!                 sigmas and the plain statistic)
//!   poor_fit  <=>  RMSE > max(noise_bound, model_tolerance_deg)
//!              <=> not within noise and RMSE > model_tolerance_deg
//! ```
//!
//! With [`Absorbed::Directions`] `D` (the directions the fit absorbs: `dq/dgamma`, and
//! `dq/dq_init` for a start posture taken from one noisy sample or fitted with a prior,
//! exact KKT columns, [`super::Sensitivity::jacobian_with_start`]),
//! `chi2 = |(I - P) r_w|^2` with `P` the projector onto the span of the whitened `D`, and
//! `p = rank D`: to first order the residual of a correct model is then noise projected off
//! `p` directions, chi-square with `n - p` degrees of freedom.
//!
//! Real movements are not exactly optimal for any cost model: on real pointing data the
//! seed paper's model reconstructs movements to an RMSE of 4.2 +- 2.2 deg, far above
//! motion-capture noise. So `within_noise` is reported but never demotes a movement; only
//! a poor fit does (status `poor_fit`), with the default allowance of 5 deg.
//!
//! Without a measured noise the noise is estimated from the fit residual itself
//! (`sigma_j^2 = SSR_j n / (n_j (n - p))`): `chi2` then equals `n - p` by construction, so
//! `within_noise` and `fit_ratio` are not applicable (`None`) and the poor-fit test uses
//! the model tolerance alone.
//!
//! The test assumes independent residuals of the stated noise (resampling that averages
//! neighbouring samples lowers their variance and makes it conservative).

use super::chi_square;
use crate::report::{FitReport, NoiseSource, SegmentStatus};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Settings of the fit verdict (`fit:` in `config/node.yaml`, also `rioc identify`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitSettings {
    /// Model-error allowance, degrees: an RMSE above it (and above the noise bound) is a
    /// poor fit. Default 5 deg: the seed paper's model fits real pointing movements to
    /// 4.2 +- 2.2 deg RMSE (RIOC, five movements of one subject).
    pub model_tolerance_deg: f64,
    /// Level of the within-noise chi-square test (default 0.999: one noise-only movement
    /// in a thousand is reported not within noise).
    pub noise_level: f64,
    /// Floor of the per-joint noise standard deviation, degrees (default 0.01).
    pub noise_floor_deg: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            model_tolerance_deg: 5.0,
            noise_level: 0.999,
            noise_floor_deg: 0.01,
        }
    }
}

/// Bad verdict settings or input; each names what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VerdictError {
    #[error("fit setting `{field}`: {reason}")]
    BadSetting { field: &'static str, reason: String },
    #[error("measured noise of joint {joint}: {value} deg is not a finite number >= 0")]
    BadNoise { joint: &'static str, value: f64 },
    #[error("residual {index} is not finite")]
    BadResidual { index: usize },
    #[error("no residuals to judge")]
    NoResiduals,
}

impl FitSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), VerdictError> {
        let bad = |field, reason: String| Err(VerdictError::BadSetting { field, reason });
        let t = self.model_tolerance_deg;
        if !(t.is_finite() && t >= 0.0) {
            return bad(
                "model_tolerance_deg",
                format!("must be finite and >= 0, got {t}"),
            );
        }
        let l = self.noise_level;
        if !(l > 0.0 && l < 1.0) {
            return bad("noise_level", format!("must be in (0, 1), got {l}"));
        }
        let f = self.noise_floor_deg;
        if !(f.is_finite() && f > 0.0) {
            return bad(
                "noise_floor_deg",
                format!("must be finite and > 0, got {f}"),
            );
        }
        Ok(())
    }
}

/// What the fit absorbs from the residual.
#[derive(Debug, Clone, PartialEq)]
pub enum Absorbed {
    /// `p` free parameters; the residual is taken as orthogonal to their directions (the
    /// fit's optimality condition) and used as it is.
    Parameters(usize),
    /// The directions themselves: one row per residual (same order), one column per
    /// direction. The residual is projected off their (whitened) span; `p` is their rank.
    Directions(DMatrix<f64>),
}

/// The verdict of one fit and the numbers that decided it.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Noise standard deviation per joint used by the test (floored), degrees.
    pub noise_deg: [f64; 2],
    pub noise_source: NoiseSource,
    /// `n`: residuals judged.
    pub residuals: usize,
    /// `p`: directions absorbed by the fit (free parameters, or the rank of the directions).
    pub free_parameters: usize,
    pub rmse_deg: f64,
    /// `sum r^2 / sigma_j^2`.
    pub chi2: f64,
    /// `chi2_{noise_level}(n - p)`; NaN when `n <= p`.
    pub chi2_bound: f64,
    /// `None` when the noise is not measured or `n <= p`.
    pub within_noise: Option<bool>,
    /// RMSE / sigma_rms; `None` when the noise is not measured.
    pub fit_ratio: Option<f64>,
    /// The RMSE at `chi2 = chi2_bound`, degrees; `None` when not measured or `n <= p`.
    pub noise_bound_deg: Option<f64>,
    pub model_tolerance_deg: f64,
    /// `RMSE > max(noise_bound, model_tolerance)`.
    pub poor_fit: bool,
}

/// Judges the residuals `r` (radians, one `[shoulder, elbow]` pair per node that carries
/// information) of a fit that absorbs `absorbed`. `measured_noise_deg`: the per-joint noise
/// standard deviation measured independently of the fit (degrees), or `None` to estimate
/// it from the residual.
pub fn judge(
    residuals: &[[f64; 2]],
    absorbed: &Absorbed,
    measured_noise_deg: Option<[f64; 2]>,
    settings: &FitSettings,
) -> Result<Verdict, VerdictError> {
    settings.validate()?;
    if residuals.is_empty() {
        return Err(VerdictError::NoResiduals);
    }
    if let Some(i) = residuals.iter().flatten().position(|v| !v.is_finite()) {
        return Err(VerdictError::BadResidual { index: i });
    }
    if let Some(noise) = measured_noise_deg {
        if let Some(j) = noise.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(VerdictError::BadNoise {
                joint: ["shoulder", "elbow"][j],
                value: noise[j],
            });
        }
    }
    let rows = residuals.len();
    let n = 2 * rows;
    if let Absorbed::Directions(d) = absorbed {
        if d.nrows() != n {
            return Err(VerdictError::BadSetting {
                field: "directions",
                reason: format!("{} rows for {n} residuals", d.nrows()),
            });
        }
        if d.iter().any(|v| !v.is_finite()) {
            return Err(VerdictError::BadSetting {
                field: "directions",
                reason: "not finite".into(),
            });
        }
    }
    let ssr: [f64; 2] = [0, 1].map(|j| residuals.iter().map(|r| r[j] * r[j]).sum());
    let rmse_deg = ((ssr[0] + ssr[1]) / n as f64).sqrt().to_degrees();
    let free_parameters = match absorbed {
        Absorbed::Parameters(p) => *p,
        Absorbed::Directions(d) => rank(d),
    };
    let dof = n.saturating_sub(free_parameters);
    let floor = settings.noise_floor_deg;
    let (noise_deg, noise_source) = match measured_noise_deg {
        Some(noise) => (noise.map(|v| v.max(floor)), NoiseSource::Measured),
        None => {
            // Per joint, SSR_j / (rows (n - p) / n): the joints share the dof loss.
            let scale = if dof > 0 {
                n as f64 / dof as f64
            } else {
                f64::NAN
            };
            let est = ssr.map(|s| (s / rows as f64 * scale).sqrt().to_degrees().max(floor));
            (est, NoiseSource::FitResidual)
        }
    };
    let sigma_rad = noise_deg.map(f64::to_radians);
    let raw_chi2 = ssr[0] / (sigma_rad[0] * sigma_rad[0]) + ssr[1] / (sigma_rad[1] * sigma_rad[1]);
    let chi2 = match absorbed {
        Absorbed::Parameters(_) => raw_chi2,
        Absorbed::Directions(d) => projected_chi2(residuals, d, sigma_rad),
    };
    let sigma_rms_deg = (0.5 * (noise_deg[0].powi(2) + noise_deg[1].powi(2))).sqrt();
    let chi2_bound = chi_square::quantile(settings.noise_level, dof);
    let measured = noise_source == NoiseSource::Measured;
    let testable = measured && dof > 0 && chi2_bound.is_finite();
    let noise_bound_deg = testable.then(|| {
        if chi2 > 0.0 && rmse_deg > 0.0 {
            rmse_deg * (chi2_bound / chi2).sqrt()
        } else {
            sigma_rms_deg * (chi2_bound / n as f64).sqrt()
        }
    });
    let allowance = noise_bound_deg
        .unwrap_or(0.0)
        .max(settings.model_tolerance_deg);
    Ok(Verdict {
        noise_deg,
        noise_source,
        residuals: n,
        free_parameters,
        rmse_deg,
        chi2,
        chi2_bound,
        within_noise: testable.then_some(chi2 <= chi2_bound),
        fit_ratio: measured.then(|| rmse_deg / sigma_rms_deg),
        noise_bound_deg,
        model_tolerance_deg: settings.model_tolerance_deg,
        poor_fit: rmse_deg > allowance,
    })
}

/// Whitened directions `D / sigma_j`, row `2 i + j` scaled by joint `j`.
fn whitened(d: &DMatrix<f64>, sigma_rad: [f64; 2]) -> DMatrix<f64> {
    DMatrix::from_fn(d.nrows(), d.ncols(), |i, k| d[(i, k)] / sigma_rad[i % 2])
}

/// Numerical rank: singular values above `1e-10` of the largest (the weights' Jacobian
/// spans 1e-4..1 and is kept whole).
fn rank(d: &DMatrix<f64>) -> usize {
    let s = d.singular_values();
    let smax = s.iter().copied().fold(0.0f64, f64::max);
    s.iter()
        .filter(|&&v| v > 1e-10 * smax && smax > 0.0)
        .count()
}

/// `|(I - P) r_w|^2`, `P` the orthogonal projector onto the span of the whitened `d`.
fn projected_chi2(residuals: &[[f64; 2]], d: &DMatrix<f64>, sigma_rad: [f64; 2]) -> f64 {
    let n = 2 * residuals.len();
    let rw = nalgebra::DVector::from_fn(n, |i, _| residuals[i / 2][i % 2] / sigma_rad[i % 2]);
    let total = rw.norm_squared();
    if d.ncols() == 0 {
        return total;
    }
    let svd = whitened(d, sigma_rad).svd(true, false);
    let smax = svd.singular_values.iter().copied().fold(0.0f64, f64::max);
    let Some(u) = svd.u else {
        return total;
    };
    let mut absorbed = 0.0;
    for (l, &s) in svd.singular_values.iter().enumerate() {
        if s > 1e-10 * smax && smax > 0.0 {
            absorbed += u.column(l).dot(&rw).powi(2);
        }
    }
    (total - absorbed).max(0.0)
}

impl Verdict {
    /// The segment status given the outer loop's: `poor_fit` replaces `converged`,
    /// `stalled` and `max_iterations`; `failed` and `rejected` stay.
    pub fn status(&self, outer: SegmentStatus) -> SegmentStatus {
        if self.poor_fit {
            outer.worst(SegmentStatus::PoorFit)
        } else {
            outer
        }
    }

    /// What the poor-fit test compared, e.g. "the model does not explain this movement:
    /// RMSE 7.31 deg > 5.00 deg = max(noise bound 0.39 deg, model tolerance 5.00 deg)".
    pub fn poor_fit_reason(&self) -> String {
        let bound = self.noise_bound_deg.unwrap_or(0.0);
        let noise = match self.noise_bound_deg {
            Some(b) => format!("noise bound {b:.2} deg, "),
            None => String::new(),
        };
        format!(
            "the model does not explain this movement: RMSE {:.2} deg > {:.2} deg = \
             max({noise}model tolerance {:.2} deg)",
            self.rmse_deg,
            bound.max(self.model_tolerance_deg),
            self.model_tolerance_deg
        )
    }

    /// One line on the within-noise test (or why it does not apply).
    pub fn noise_summary(&self) -> String {
        let [s, e] = self.noise_deg;
        match (self.noise_source, self.within_noise) {
            (NoiseSource::FitResidual, _) => format!(
                "warning: no measured noise, estimated from the fit residual ({s:.3}, \
                 {e:.3} deg); within-noise test not applicable"
            ),
            (NoiseSource::Measured, Some(within)) => format!(
                "{} noise: chi2 {:.1} {} {:.1} (dof {}, noise {s:.3}, {e:.3} deg, fit ratio \
                 {:.2})",
                if within { "within" } else { "not within" },
                self.chi2,
                if within { "<=" } else { ">" },
                self.chi2_bound,
                self.residuals - self.free_parameters.min(self.residuals),
                self.fit_ratio.unwrap_or(f64::NAN)
            ),
            (NoiseSource::Measured, None) => format!(
                "within-noise test not applicable: {} residuals for {} parameters",
                self.residuals, self.free_parameters
            ),
        }
    }

    /// The numbers for the segment report.
    pub fn report(&self) -> FitReport {
        let dof = self.residuals.saturating_sub(self.free_parameters);
        FitReport {
            noise_deg: self.noise_deg.to_vec(),
            noise_source: Some(self.noise_source),
            within_noise: self.within_noise,
            fit_ratio: self.fit_ratio,
            chi2: Some(self.chi2),
            chi2_bound: self.chi2_bound.is_finite().then_some(self.chi2_bound),
            dof: Some(dof),
            noise_bound_deg: self.noise_bound_deg,
            model_tolerance_deg: Some(self.model_tolerance_deg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P6: Absorbed = Absorbed::Parameters(6);

    fn rows(values_deg: &[[f64; 2]]) -> Vec<[f64; 2]> {
        values_deg.iter().map(|r| r.map(f64::to_radians)).collect()
    }

    #[test]
    fn chi2_bound_and_poor_fit_follow_the_formulas() {
        // 50 rows of +-0.3 deg: RMSE 0.3 deg, chi2 = n = 100 at sigma 0.3.
        let r: Vec<[f64; 2]> = (0..50)
            .map(|i| if i % 2 == 0 { [0.3, -0.3] } else { [-0.3, 0.3] })
            .collect();
        let v = judge(&rows(&r), &P6, Some([0.3, 0.3]), &FitSettings::default()).expect("ok");
        assert_eq!((v.residuals, v.free_parameters), (100, 6));
        assert!((v.chi2 - 100.0).abs() < 1e-9, "{}", v.chi2);
        assert!((v.rmse_deg - 0.3).abs() < 1e-12);
        let bound = chi_square::quantile(0.999, 94);
        assert_eq!(v.chi2_bound, bound);
        assert_eq!(v.within_noise, Some(true));
        assert!((v.fit_ratio.unwrap_or(0.0) - 1.0).abs() < 1e-12);
        let nb = v.noise_bound_deg.unwrap_or(0.0);
        assert!((nb - 0.3 * (bound / 100.0).sqrt()).abs() < 1e-12);
        assert!(!v.poor_fit);
        assert_eq!(v.status(SegmentStatus::Stalled), SegmentStatus::Stalled);
        // Half the noise: chi2 = 400 > bound, still no poor fit (0.3 deg < 5 deg).
        let v = judge(&rows(&r), &P6, Some([0.15, 0.15]), &FitSettings::default()).expect("ok");
        assert_eq!(v.within_noise, Some(false));
        assert!(!v.poor_fit);
        assert!(
            v.noise_summary().starts_with("not within noise"),
            "{}",
            v.noise_summary()
        );
    }

    #[test]
    fn absorbed_directions_are_projected_out() {
        // A 1 deg offset on the shoulder (one direction) plus +-0.3 deg alternating noise.
        let r: Vec<[f64; 2]> = (0..50)
            .map(|i| {
                let s = if i % 2 == 0 { 0.3 } else { -0.3 };
                [1.0 + s, -s]
            })
            .collect();
        let s = FitSettings::default();
        let plain = judge(&rows(&r), &Absorbed::Parameters(1), Some([0.3; 2]), &s).expect("ok");
        assert_eq!(plain.within_noise, Some(false));
        let offset = DMatrix::from_fn(100, 1, |i, _| if i % 2 == 0 { 1.0 } else { 0.0 });
        let v = judge(&rows(&r), &Absorbed::Directions(offset), Some([0.3; 2]), &s).expect("ok");
        assert_eq!(v.free_parameters, 1);
        assert!((v.chi2 - 100.0).abs() < 1e-9, "{}", v.chi2);
        assert_eq!(v.within_noise, Some(true));
        // The noise bound scales this residual's RMSE to the bound.
        let nb = v.noise_bound_deg.unwrap_or(0.0);
        assert!((nb - v.rmse_deg * (v.chi2_bound / v.chi2).sqrt()).abs() < 1e-12);
        // Two identical columns have rank 1; a wrong row count is an error.
        let twice = DMatrix::from_fn(100, 2, |i, _| if i % 2 == 0 { 1.0 } else { 0.0 });
        let v = judge(&rows(&r), &Absorbed::Directions(twice), Some([0.3; 2]), &s).expect("ok");
        assert_eq!(v.free_parameters, 1);
        let short = DMatrix::from_element(99, 1, 1.0);
        let e = judge(&rows(&r), &Absorbed::Directions(short), None, &s).expect_err("rows");
        assert!(e.to_string().contains("99 rows for 100 residuals"), "{e}");
    }

    #[test]
    fn poor_fit_needs_both_bounds_exceeded() {
        let r = vec![[6.0, -6.0]; 40];
        let s = FitSettings::default();
        let v = judge(&rows(&r), &P6, Some([0.3, 0.3]), &s).expect("ok");
        assert!(v.poor_fit && v.within_noise == Some(false));
        assert_eq!(v.status(SegmentStatus::Converged), SegmentStatus::PoorFit);
        assert_eq!(
            v.status(SegmentStatus::MaxIterations),
            SegmentStatus::PoorFit
        );
        assert_eq!(v.status(SegmentStatus::Failed), SegmentStatus::Failed);
        assert_eq!(v.status(SegmentStatus::Rejected), SegmentStatus::Rejected);
        let why = v.poor_fit_reason();
        assert!(why.starts_with("the model does not explain this movement: RMSE 6.00 deg"));
        assert!(why.contains("model tolerance 5.00 deg"), "{why}");
        // 5 deg of measured noise: the noise bound (> 6 deg) covers the RMSE.
        let v = judge(&rows(&r), &P6, Some([5.0, 5.0]), &s).expect("ok");
        assert!(!v.poor_fit && v.within_noise == Some(true), "{v:?}");
        // A tighter tolerance catches a smaller RMSE.
        let tight = FitSettings {
            model_tolerance_deg: 1.0,
            ..s.clone()
        };
        let v = judge(&rows(&vec![[2.0, 2.0]; 40]), &P6, Some([0.3, 0.3]), &tight).expect("ok");
        assert!(v.poor_fit);
    }

    #[test]
    fn noise_from_the_residual_is_flagged_and_not_tested() {
        let r = vec![[1.0, -2.0]; 30];
        let v = judge(&rows(&r), &P6, None, &FitSettings::default()).expect("ok");
        assert_eq!(v.noise_source, NoiseSource::FitResidual);
        assert_eq!(
            (v.within_noise, v.fit_ratio, v.noise_bound_deg),
            (None, None, None)
        );
        // chi2 = n - p by construction.
        assert!((v.chi2 - 54.0).abs() < 1e-9, "{}", v.chi2);
        assert!((v.noise_deg[1] / v.noise_deg[0] - 2.0).abs() < 1e-12);
        assert!(!v.poor_fit);
        assert!(v.noise_summary().starts_with("warning: no measured noise"));
        // A large residual is still a poor fit by the model tolerance alone.
        let v = judge(
            &rows(&vec![[8.0, 8.0]; 30]),
            &P6,
            None,
            &FitSettings::default(),
        );
        assert!(v.expect("ok").poor_fit);
    }

    #[test]
    fn noise_free_residuals_use_the_floor() {
        let r = vec![[1e-9, -1e-9]; 50];
        let v = judge(&r, &P6, Some([0.0, 0.0]), &FitSettings::default()).expect("ok");
        assert_eq!(v.noise_deg, [0.01, 0.01]);
        assert_eq!(v.within_noise, Some(true));
        let rep = v.report();
        assert_eq!(rep.noise_deg, vec![0.01, 0.01]);
        assert_eq!(rep.dof, Some(94));
        assert_eq!(rep.noise_source, Some(NoiseSource::Measured));
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let s = FitSettings::default();
        let r = vec![[0.0, 0.0]; 10];
        let e = judge(&r, &P6, Some([0.3, f64::NAN]), &s).expect_err("NaN noise");
        assert!(
            matches!(e, VerdictError::BadNoise { joint: "elbow", .. }),
            "{e}"
        );
        assert!(e.to_string().contains("joint elbow"), "{e}");
        assert!(judge(&r, &P6, Some([-1.0, 0.3]), &s).is_err());
        assert_eq!(judge(&[], &P6, None, &s), Err(VerdictError::NoResiduals));
        let e = judge(&[[0.0, f64::INFINITY]], &P6, None, &s).expect_err("inf");
        assert_eq!(e, VerdictError::BadResidual { index: 1 });
        for (bad, field) in [
            (
                FitSettings {
                    model_tolerance_deg: -1.0,
                    ..s.clone()
                },
                "model_tolerance_deg",
            ),
            (
                FitSettings {
                    noise_level: 1.0,
                    ..s.clone()
                },
                "noise_level",
            ),
            (
                FitSettings {
                    noise_floor_deg: 0.0,
                    ..s.clone()
                },
                "noise_floor_deg",
            ),
        ] {
            let e = bad.validate().expect_err(field);
            assert!(e.to_string().contains(field), "{e}");
        }
        // Fewer residuals than parameters: no test, but the RMSE still counts.
        let v = judge(&rows(&[[9.0, 9.0]]), &P6, Some([0.3, 0.3]), &s).expect("ok");
        assert_eq!(v.within_noise, None);
        assert!(v.poor_fit);
        assert!(v.noise_summary().contains("not applicable"));
    }
}
