//! The identification report: one entry per detected movement segment.
//!
//! The same schema is written by `rioc identify` (one segment), `rioc replay` (every segment
//! of a recording, rejected ones included) and mirrored by the node's `CostWeights` message.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Outcome of one segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentStatus {
    /// The identification converged.
    Converged,
    /// The outer loop stopped on its iteration or time budget.
    MaxIterations,
    /// A numerical failure (DOC not solved, singular system) prevented identification.
    Failed,
    /// The segment is not a pointing movement (or is unusable) and was not identified.
    Rejected,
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
        }
    }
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

/// A whole report file: how it was made, then one entry per segment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    #[serde(flatten)]
    pub run: RunInfo,
    pub segments: Vec<SegmentReport>,
}
