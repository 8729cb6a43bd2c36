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

/// Identification method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Riemannian IOC: Gauss-Newton on the DOC solution manifold (paper section IV).
    #[default]
    Rioc,
    /// Derivative-free bilevel IOC around the same DOC (paper eq. bilevel).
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

/// A whole report file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub segments: Vec<SegmentReport>,
}
