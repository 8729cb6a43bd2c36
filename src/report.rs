//! The identification report: one entry per detected movement segment.
//!
//! The same schema is written by `rioc identify` (one segment), `rioc replay` (every segment
//! of a recording, rejected ones included) and mirrored by the node's `CostWeights` message.

use crate::ioc::pool::subject::ReportConsistency;
pub use crate::ioc::pool::{SubjectReport, SubjectUpdate};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Outcome of one segment. When several apply, the report carries the one of highest
/// [`SegmentStatus::precedence`]: `rejected` > `failed` > `poor_fit` > `stalled` =
/// `max_iterations` > `converged`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentStatus {
    /// The outer loop met its convergence test and the model explains the movement (the
    /// RMSE is within the fit tolerance, [`crate::ioc::verdict`]).
    Converged,
    /// The outer loop stopped on its iteration, DOC-solve or time budget.
    MaxIterations,
    /// A numerical failure (DOC not solved, singular system) prevented identification.
    Failed,
    /// The segment is not a pointing movement (or is unusable: queue full, shutdown) and
    /// was not identified; the reason says which.
    Rejected,
    /// Identified, but the model does not explain the movement: the RMSE is above both the
    /// noise bound and the model-error allowance `fit.model_tolerance_deg`.
    PoorFit,
    /// The outer loop stopped without meeting its convergence test (e.g. a run of
    /// rejected Levenberg-Marquardt steps, or the optimiser's round-off limit).
    Stalled,
}

impl SegmentStatus {
    /// The name used in reports and messages (`converged`, `max_iterations`, ...).
    pub fn name(self) -> String {
        serde_json::to_value(self)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_else(|| format!("{self:?}"))
    }

    /// The `status` constant used in `rioc_msgs/CostWeights`.
    pub fn code(self) -> u8 {
        match self {
            SegmentStatus::Converged => 0,
            SegmentStatus::MaxIterations => 1,
            SegmentStatus::Failed => 2,
            SegmentStatus::Rejected => 3,
            SegmentStatus::PoorFit => 4,
            SegmentStatus::Stalled => 5,
        }
    }

    /// Every status, in code order.
    pub const ALL: [SegmentStatus; 6] = [
        SegmentStatus::Converged,
        SegmentStatus::MaxIterations,
        SegmentStatus::Failed,
        SegmentStatus::Rejected,
        SegmentStatus::PoorFit,
        SegmentStatus::Stalled,
    ];

    /// The status of a `CostWeights` code; `None` for a code this version does not know.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.code() == code)
    }

    /// The snake_case name used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            SegmentStatus::Converged => "converged",
            SegmentStatus::MaxIterations => "max_iterations",
            SegmentStatus::Failed => "failed",
            SegmentStatus::Rejected => "rejected",
            SegmentStatus::PoorFit => "poor_fit",
            SegmentStatus::Stalled => "stalled",
        }
    }

    /// Rank in the precedence `rejected` (4) > `failed` (3) > `poor_fit` (2) > `stalled` =
    /// `max_iterations` (1) > `converged` (0): a segment to which several apply reports
    /// the highest.
    pub fn precedence(self) -> u8 {
        match self {
            SegmentStatus::Converged => 0,
            SegmentStatus::MaxIterations | SegmentStatus::Stalled => 1,
            SegmentStatus::PoorFit => 2,
            SegmentStatus::Failed => 3,
            SegmentStatus::Rejected => 4,
        }
    }

    /// The status of higher precedence (`self` on a tie).
    pub fn worst(self, other: SegmentStatus) -> SegmentStatus {
        if other.precedence() > self.precedence() {
            other
        } else {
            self
        }
    }
}

/// Where a segment's noise figures come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// Measured independently of the fit (rest periods, `--noise-deg`).
    Measured,
    /// Estimated from the fit residual (no measurement): the within-noise test is then
    /// not applicable.
    FitResidual,
}

/// The fit verdict's numbers of one segment (see [`crate::ioc::verdict`]); flattened into
/// [`SegmentReport`], every field absent/empty when not available.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FitReport {
    /// Joint-angle noise standard deviation per joint (degrees, joint order), as used by
    /// the verdict (floored at `fit.noise_floor_deg`).
    pub noise_deg: Vec<f64>,
    pub noise_source: Option<NoiseSource>,
    /// `chi2 <= chi2_bound`: the residual is explained by the noise alone.
    pub within_noise: Option<bool>,
    /// RMSE / noise (root-mean-square of the per-joint noise).
    pub fit_ratio: Option<f64>,
    /// `sum r^2 / sigma_joint^2` over the residuals that carry information.
    pub chi2: Option<f64>,
    /// The chi-square quantile at `fit.noise_level` for `dof` degrees of freedom.
    pub chi2_bound: Option<f64>,
    /// Degrees of freedom: residuals minus free parameters.
    pub dof: Option<usize>,
    /// The RMSE at which `chi2` reaches `chi2_bound`, degrees.
    pub noise_bound_deg: Option<f64>,
    /// The model-error allowance used (`fit.model_tolerance_deg`), degrees.
    pub model_tolerance_deg: Option<f64>,
}

/// Identification method (also the `--method` values of the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Riemannian IOC: projected Levenberg-Marquardt with the Riemannian Jacobian of the DOC
    /// solution (paper section IV).
    #[default]
    Rioc,
    /// Derivative-free bilevel IOC around the same DOC (Powell; COBYLA in `bench ioc`).
    Bilevel,
}

impl Method {
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Rioc => "rioc",
            Method::Bilevel => "bilevel",
        }
    }
}

/// Which movement a report is about: known before any identification starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentSpan {
    pub id: u32,
    /// Onset, seconds (see [`SegmentReport::start`]).
    pub start: f64,
    /// Offset, seconds, same origin as `start`.
    pub end: f64,
}

/// One segment's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentReport {
    pub id: u32,
    /// Onset, seconds (from the first message for recordings, from the first CSV sample).
    pub start: f64,
    /// Offset, seconds, same origin as `start`.
    pub end: f64,
    pub status: SegmentStatus,
    /// Human-readable reason for the status (why rejected / failed / stopped).
    #[serde(default)]
    pub reason: String,
    /// Cost name -> identified weight (weights sum to 1). Empty when rejected.
    pub weights: BTreeMap<String, f64>,
    /// Cost name -> standard deviation of the weight (Gauss-Newton covariance).
    pub weight_std: BTreeMap<String, f64>,
    /// Joint-angle RMSE between reconstruction and observation, degrees.
    pub rmse_deg: Option<f64>,
    pub solve_time_s: f64,
    pub doc_solves: u32,
    pub method: Method,
    /// Singular values of the Riemannian Jacobian dq/dgamma at the solution (largest first).
    pub singular_values: Vec<f64>,
    /// The id of the segment this one continues (emitted just before it, rejected, and
    /// covered by this one from its onset: the two were one movement); `null` for a
    /// movement of its own.
    #[serde(default)]
    pub continues: Option<u32>,
    /// Noise and fit verdict (`noise_deg`, `within_noise`, `fit_ratio`, ...), flattened
    /// (boxed: most of a report's size, and absent for rejected segments).
    #[serde(flatten, default)]
    pub fit: Box<FitReport>,
}

impl SegmentReport {
    /// A report without identification results: a rejected segment, or one whose
    /// identification failed before any DOC solve (or crashed).
    pub fn unidentified(
        span: SegmentSpan,
        method: Method,
        status: SegmentStatus,
        reason: String,
    ) -> Self {
        Self {
            id: span.id,
            start: span.start,
            end: span.end,
            status,
            reason,
            weights: BTreeMap::new(),
            weight_std: BTreeMap::new(),
            rmse_deg: None,
            solve_time_s: 0.0,
            doc_solves: 0,
            method,
            singular_values: Vec::new(),
            continues: None,
            fit: Box::default(),
        }
    }

    /// The report's span.
    pub fn span(&self) -> SegmentSpan {
        SegmentSpan {
            id: self.id,
            start: self.start,
            end: self.end,
        }
    }
}

/// What a report was computed with, so that it can be reproduced.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunInfo {
    /// `CARGO_PKG_VERSION` of the binary that wrote the report.
    pub rioc_version: String,
    /// The subcommand, e.g. `identify`, `replay`, `bench ioc`.
    pub command: String,
    /// Where the arm config came from: a path, or `built-in config/arm.yaml`.
    pub config: String,
    /// The arm model as used (sections `arm`, `limits`, `costs`).
    pub arm: serde_json::Value,
    /// The settings as used: the identification settings (with the DOC solver) for
    /// `identify`; all node parameters for `replay`.
    pub settings: serde_json::Value,
    /// Every seed of the run by name (e.g. `ioc.seed`, `noise`).
    pub seeds: BTreeMap<String, u64>,
}

impl RunInfo {
    /// The run info of this binary for `command`; `arm` and `settings` are serialised.
    pub fn new<A: Serialize, S: Serialize>(
        command: &str,
        config: &str,
        arm: &A,
        settings: &S,
        seeds: &[(&str, u64)],
    ) -> Self {
        Self {
            rioc_version: env!("CARGO_PKG_VERSION").to_string(),
            command: command.to_string(),
            config: config.to_string(),
            arm: serde_json::to_value(arm).unwrap_or(serde_json::Value::Null),
            settings: serde_json::to_value(settings).unwrap_or(serde_json::Value::Null),
            seeds: seeds.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        }
    }
}

/// A whole report file: how it was made, one entry per segment, and the person's pooled
/// weights (issue 8).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    #[serde(flatten)]
    pub run: RunInfo,
    pub segments: Vec<SegmentReport>,
    /// The final pooled estimate; `null` when nothing was pooled.
    #[serde(default)]
    pub subject: Option<SubjectReport>,
    /// One entry per update of the estimate (after each segment, pooled or not), in
    /// segment-id order.
    #[serde(default)]
    pub subject_history: Vec<SubjectReport>,
}

/// The report's `"subject_history"` entry of one update: the `"subject"` object's shape,
/// also before anything is pooled (weights, covariance and `rmse_deg` then empty).
pub fn subject_history_entry(u: &SubjectUpdate) -> SubjectReport {
    u.report().unwrap_or_else(|| SubjectReport {
        estimate_id: u.estimate_id,
        movements_used: u.movements_used,
        used: u.used_segment_ids.clone(),
        excluded: u.excluded.clone(),
        weights: BTreeMap::new(),
        weight_std: BTreeMap::new(),
        covariance: Vec::new(),
        singular_values: Vec::new(),
        condition: None,
        consistency: u
            .consistency
            .iter()
            .map(|c| ReportConsistency {
                id: c.id,
                statistic: c.statistic,
                p_value: c.p_value,
                consistent: c.consistent,
            })
            .collect(),
        rmse_deg: BTreeMap::new(),
        last_segment_id: u.last_segment_id,
        status: u.status,
        timing: BTreeMap::new(),
    })
}

impl Report {
    /// Sets `"subject"` (the last update's estimate) and `"subject_history"` from the
    /// updates in the order they were applied.
    pub fn set_subject(&mut self, updates: &[SubjectUpdate]) {
        self.subject = updates.last().and_then(SubjectUpdate::report);
        self.subject_history = updates.iter().map(subject_history_entry).collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_numbers_sit_at_the_top_level_and_old_reports_still_parse() {
        let mut seg = SegmentReport {
            id: 1,
            start: 0.5,
            end: 1.5,
            status: SegmentStatus::PoorFit,
            reason: "the model does not explain this movement".into(),
            weights: BTreeMap::new(),
            weight_std: BTreeMap::new(),
            rmse_deg: Some(6.0),
            solve_time_s: 0.1,
            doc_solves: 20,
            method: Method::Rioc,
            singular_values: vec![],
            continues: None,
            fit: Box::default(),
        };
        seg.fit.noise_deg = vec![0.3, 0.2];
        seg.fit.within_noise = Some(false);
        seg.fit.noise_source = Some(NoiseSource::Measured);
        let v = serde_json::to_value(&seg).expect("json");
        assert_eq!(v["status"], "poor_fit");
        assert_eq!(v["noise_deg"], serde_json::json!([0.3, 0.2]));
        assert_eq!(v["within_noise"], false);
        assert_eq!(v["noise_source"], "measured");
        assert!(v["fit_ratio"].is_null());
        let back: SegmentReport = serde_json::from_value(v.clone()).expect("round trip");
        assert_eq!(back, seg);
        // A report written before the verdict fields existed.
        let mut old = v;
        for k in [
            "noise_deg",
            "within_noise",
            "fit_ratio",
            "noise_source",
            "chi2",
            "dof",
            "continues",
        ] {
            old.as_object_mut().map(|o| o.remove(k));
        }
        let back: SegmentReport = serde_json::from_value(old).expect("old report");
        assert!(back.fit.noise_deg.is_empty() && back.fit.within_noise.is_none());
    }

    #[test]
    fn precedence_orders_the_statuses() {
        use SegmentStatus::*;
        assert_eq!(Converged.worst(Stalled), Stalled);
        assert_eq!(Stalled.worst(MaxIterations), Stalled);
        assert_eq!(MaxIterations.worst(Stalled), MaxIterations);
        assert_eq!(Stalled.worst(PoorFit), PoorFit);
        assert_eq!(PoorFit.worst(Failed), Failed);
        assert_eq!(Failed.worst(Rejected), Rejected);
        assert_eq!(Rejected.worst(Converged), Rejected);
        for s in SegmentStatus::ALL {
            assert_eq!(SegmentStatus::from_code(s.code()), Some(s));
            let name = serde_json::to_value(s).expect("json");
            assert_eq!(name, s.as_str());
        }
        assert_eq!(SegmentStatus::from_code(6), None);
    }
}
