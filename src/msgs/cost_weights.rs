//! `rioc_msgs/msg/CostWeights`: the node's output, one message per detected segment.
//!
//! The definition text is the committed `msg/rioc_msgs/msg/CostWeights.msg`, so the Rust
//! mirror, the MCAP schema and the package rclpy users build cannot drift apart.

use super::{merge_dependencies, Header, RosMessage, Time};
use crate::report::{SegmentReport, SegmentStatus};
use serde::{Deserialize, Serialize};

/// Identified cost weights of one movement segment (mirror of `SegmentReport`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CostWeights {
    pub header: Header,
    pub segment_id: u32,
    pub segment_start: Time,
    pub segment_end: Time,
    pub cost_names: Vec<String>,
    pub weights: Vec<f64>,
    pub weight_std: Vec<f64>,
    /// NaN when there is no reconstruction.
    pub rmse_deg: f64,
    /// One of the `STATUS_*` constants ([`SegmentStatus::code`]).
    pub status: u8,
    pub reason: String,
    pub doc_solves: u32,
    pub solve_time_s: f64,
    pub method: String,
    pub singular_values: Vec<f64>,
    /// Joint-angle noise standard deviation per joint, degrees (`joint_names` order).
    pub noise_deg: Vec<f64>,
    /// The residual is explained by the noise (chi-square test); false when not available.
    pub within_noise: bool,
    /// RMSE / noise; NaN when not available.
    pub fit_ratio: f64,
    /// This movement continues segment `segment_id - 1` (published rejected before).
    pub continues_previous: bool,
}

impl CostWeights {
    pub const STATUS_CONVERGED: u8 = 0;
    pub const STATUS_MAX_ITERATIONS: u8 = 1;
    pub const STATUS_FAILED: u8 = 2;
    pub const STATUS_REJECTED: u8 = 3;
    pub const STATUS_POOR_FIT: u8 = 4;
    pub const STATUS_STALLED: u8 = 5;

    /// Builds the message of a segment report. `segment_start`/`segment_end` are absolute
    /// stamps (the report holds seconds from the first message). Cost names are the union of
    /// the report's weight and std names in sorted order; a missing value is NaN.
    pub fn from_report(
        report: &SegmentReport,
        header: Header,
        segment_start: Time,
        segment_end: Time,
    ) -> Self {
        let mut cost_names: Vec<String> = report.weights.keys().cloned().collect();
        for name in report.weight_std.keys() {
            if !report.weights.contains_key(name) {
                cost_names.push(name.clone());
            }
        }
        cost_names.sort();
        let weights = cost_names
            .iter()
            .map(|n| report.weights.get(n).copied().unwrap_or(f64::NAN))
            .collect();
        let weight_std = cost_names
            .iter()
            .map(|n| report.weight_std.get(n).copied().unwrap_or(f64::NAN))
            .collect();
        Self {
            header,
            segment_id: report.id,
            segment_start,
            segment_end,
            cost_names,
            weights,
            weight_std,
            rmse_deg: report.rmse_deg.unwrap_or(f64::NAN),
            status: report.status.code(),
            reason: report.reason.clone(),
            doc_solves: report.doc_solves,
            solve_time_s: report.solve_time_s,
            method: report.method.as_str().to_string(),
            singular_values: report.singular_values.clone(),
            noise_deg: report.fit.noise_deg.clone(),
            within_noise: report.fit.within_noise.unwrap_or(false),
            fit_ratio: report.fit.fit_ratio.unwrap_or(f64::NAN),
            continues_previous: report.continues.is_some(),
        }
    }

    /// The status as the report enum; `None` for a code this version does not know.
    pub fn segment_status(&self) -> Option<SegmentStatus> {
        SegmentStatus::from_code(self.status)
    }
}

impl RosMessage for CostWeights {
    const TYPE_NAME: &'static str = "rioc_msgs/msg/CostWeights";
    const MSG_TEXT: &'static str = include_str!("../../msg/rioc_msgs/msg/CostWeights.msg");
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        merge_dependencies(&[
            vec![(Header::TYPE_NAME, Header::MSG_TEXT)],
            Header::dependencies(),
        ])
    }
}
impl ros2_client::Message for CostWeights {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Method;
    use std::collections::BTreeMap;

    fn report(status: SegmentStatus) -> SegmentReport {
        SegmentReport {
            id: 7,
            start: 1.0,
            end: 2.5,
            status,
            reason: "why".into(),
            weights: BTreeMap::from([("torque".into(), 0.25), ("jerk".into(), 0.75)]),
            weight_std: BTreeMap::from([("jerk".into(), 0.01), ("energy".into(), 0.2)]),
            rmse_deg: None,
            solve_time_s: 0.5,
            doc_solves: 12,
            method: Method::Bilevel,
            singular_values: vec![3.0, 1.0],
            continues: Some(6),
            fit: Box::new(crate::report::FitReport {
                noise_deg: vec![0.3, 0.5],
                within_noise: Some(true),
                fit_ratio: Some(1.1),
                ..Default::default()
            }),
        }
    }

    #[test]
    fn from_report_aligns_names_and_codes() {
        let start = Time {
            sec: 10,
            nanosec: 0,
        };
        let end = Time {
            sec: 11,
            nanosec: 500_000_000,
        };
        let msg = CostWeights::from_report(
            &report(SegmentStatus::Failed),
            Header::default(),
            start,
            end,
        );
        assert_eq!(msg.cost_names, ["energy", "jerk", "torque"]);
        assert!(msg.weights[0].is_nan());
        assert_eq!(&msg.weights[1..], &[0.75, 0.25]);
        assert_eq!(msg.weight_std[..2], [0.2, 0.01]);
        assert!(msg.weight_std[2].is_nan());
        assert!(msg.rmse_deg.is_nan());
        assert_eq!(msg.status, CostWeights::STATUS_FAILED);
        assert_eq!(msg.method, "bilevel");
        assert_eq!((msg.segment_id, msg.doc_solves), (7, 12));
        assert_eq!((msg.segment_start, msg.segment_end), (start, end));
        assert_eq!(msg.segment_status(), Some(SegmentStatus::Failed));
        assert_eq!(msg.noise_deg, [0.3, 0.5]);
        assert!(msg.within_noise);
        assert_eq!(msg.fit_ratio, 1.1);
        assert!(msg.continues_previous);
        // Not available: false and NaN.
        let mut bare = report(SegmentStatus::Rejected);
        *bare.fit = Default::default();
        bare.continues = None;
        let msg = CostWeights::from_report(&bare, Header::default(), start, end);
        assert!(msg.noise_deg.is_empty() && !msg.within_noise && msg.fit_ratio.is_nan());
        assert!(!msg.continues_previous);
    }

    #[test]
    fn status_constants_match_report_codes_and_msg_text() {
        for (status, code, name) in [
            (
                SegmentStatus::Converged,
                CostWeights::STATUS_CONVERGED,
                "STATUS_CONVERGED",
            ),
            (
                SegmentStatus::MaxIterations,
                CostWeights::STATUS_MAX_ITERATIONS,
                "STATUS_MAX_ITERATIONS",
            ),
            (
                SegmentStatus::Failed,
                CostWeights::STATUS_FAILED,
                "STATUS_FAILED",
            ),
            (
                SegmentStatus::Rejected,
                CostWeights::STATUS_REJECTED,
                "STATUS_REJECTED",
            ),
            (
                SegmentStatus::PoorFit,
                CostWeights::STATUS_POOR_FIT,
                "STATUS_POOR_FIT",
            ),
            (
                SegmentStatus::Stalled,
                CostWeights::STATUS_STALLED,
                "STATUS_STALLED",
            ),
        ] {
            assert_eq!(status.code(), code);
            assert!(CostWeights::MSG_TEXT.contains(&format!("uint8 {name}={code}\n")));
            assert_eq!(msg_status(status.code()), Some(status));
        }
        // Every status has a constant: the message text defines exactly these six.
        assert_eq!(CostWeights::MSG_TEXT.matches("uint8 STATUS_").count(), 6);
        let msg = CostWeights {
            status: 9,
            ..Default::default()
        };
        assert_eq!(msg.segment_status(), None);
    }

    fn msg_status(code: u8) -> Option<SegmentStatus> {
        CostWeights {
            status: code,
            ..Default::default()
        }
        .segment_status()
    }
}
