//! `rioc_msgs/msg/SubjectWeights`: the person's pooled cost weights, published after each
//! pointing movement on `~/subject_weights`.
//!
//! The definition text is the committed `msg/rioc_msgs/msg/SubjectWeights.msg`, so the Rust
//! mirror, the MCAP schema and the package rclpy users build cannot drift apart.

use super::{merge_dependencies, Header, RosMessage};
use crate::ioc::pool::subject::SubjectUpdate;
use serde::{Deserialize, Serialize};

/// Mirror of `SubjectWeights.msg` (field order = CDR order).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SubjectWeights {
    pub header: Header,
    /// Increments when a change or a reset starts a new estimate.
    pub estimate_id: u32,
    pub movements_used: u32,
    pub used_segment_ids: Vec<u32>,
    pub excluded_segment_ids: Vec<u32>,
    /// Same order as `excluded_segment_ids`.
    pub excluded_reasons: Vec<String>,
    pub cost_names: Vec<String>,
    /// Same order as `cost_names`, sum 1 (empty while nothing is pooled).
    pub weights: Vec<f64>,
    pub weight_std: Vec<f64>,
    /// Row-major, `len(cost_names)^2`.
    pub covariance: Vec<f64>,
    /// Of the stacked Jacobian, largest first.
    pub singular_values: Vec<f64>,
    /// NaN while nothing is pooled.
    pub condition: f64,
    pub last_segment_id: u32,
    /// NaN when the triggering movement was not tested.
    pub last_consistency_statistic: f64,
    pub last_consistency_p_value: f64,
    pub last_consistent: bool,
}

impl SubjectWeights {
    /// The message of one estimator update.
    pub fn from_update(update: &SubjectUpdate, header: Header) -> Self {
        Self {
            header,
            estimate_id: update.estimate_id,
            movements_used: update.movements_used,
            used_segment_ids: update.used_segment_ids.clone(),
            excluded_segment_ids: update.excluded.iter().map(|e| e.id).collect(),
            excluded_reasons: update.excluded.iter().map(|e| e.reason.clone()).collect(),
            cost_names: update.cost_names.clone(),
            weights: update.weights.clone(),
            weight_std: update.weight_std.clone(),
            covariance: update.covariance.clone(),
            singular_values: update.singular_values.clone(),
            condition: update.condition.unwrap_or(f64::NAN),
            last_segment_id: update.last_segment_id,
            last_consistency_statistic: update.last_consistency_statistic(),
            last_consistency_p_value: update.last_consistency_p_value(),
            last_consistent: update.last_consistent(),
        }
    }
}

impl RosMessage for SubjectWeights {
    const TYPE_NAME: &'static str = "rioc_msgs/msg/SubjectWeights";
    const MSG_TEXT: &'static str = include_str!("../../msg/rioc_msgs/msg/SubjectWeights.msg");
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        merge_dependencies(&[
            vec![(Header::TYPE_NAME, Header::MSG_TEXT)],
            Header::dependencies(),
        ])
    }
}
impl ros2_client::Message for SubjectWeights {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ioc::pool::subject::{ConsistencyRecord, Exclusion};

    /// The field lines of the .msg text: (type, name), comments and blanks dropped.
    fn msg_fields(text: &str) -> Vec<(String, String)> {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut it = l.split_whitespace();
                let ty = it.next().unwrap_or("").to_string();
                let name = it.next().unwrap_or("").to_string();
                (ty, name)
            })
            .collect()
    }

    #[test]
    fn msg_text_has_the_fields_of_issue_8_in_order() {
        let want = [
            ("std_msgs/Header", "header"),
            ("uint32", "estimate_id"),
            ("uint32", "movements_used"),
            ("uint32[]", "used_segment_ids"),
            ("uint32[]", "excluded_segment_ids"),
            ("string[]", "excluded_reasons"),
            ("string[]", "cost_names"),
            ("float64[]", "weights"),
            ("float64[]", "weight_std"),
            ("float64[]", "covariance"),
            ("float64[]", "singular_values"),
            ("float64", "condition"),
            ("uint32", "last_segment_id"),
            ("float64", "last_consistency_statistic"),
            ("float64", "last_consistency_p_value"),
            ("bool", "last_consistent"),
        ];
        let got = msg_fields(SubjectWeights::MSG_TEXT);
        let want: Vec<(String, String)> = want
            .iter()
            .map(|(t, n)| (t.to_string(), n.to_string()))
            .collect();
        assert_eq!(got, want);
        // Every field line is commented, on its line or the line above.
        let lines: Vec<&str> = SubjectWeights::MSG_TEXT.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let field = !l.trim().is_empty() && !l.trim_start().starts_with('#');
            if field {
                let above = i > 0 && lines[i - 1].trim_start().starts_with('#');
                assert!(l.contains('#') || above, "field without a comment: {l}");
            }
        }
    }

    #[test]
    fn from_update_carries_every_field() {
        let mut u = SubjectUpdate::empty(3, 9);
        u.movements_used = 2;
        u.used_segment_ids = vec![1, 4];
        u.excluded = vec![
            Exclusion {
                id: 2,
                reason: "poor fit".into(),
            },
            Exclusion {
                id: 9,
                reason: "inconsistent".into(),
            },
        ];
        u.weights = vec![1.0 / 7.0; 7];
        u.weight_std = vec![0.01; 7];
        u.covariance = vec![1e-4; 49];
        u.singular_values = vec![5.0, 1.0];
        u.condition = Some(5.0);
        u.last_consistency = Some(ConsistencyRecord {
            id: 9,
            statistic: Some(7.5),
            p_value: Some(1e-4),
            dof: [6, 90],
            consistent: false,
        });
        let m = SubjectWeights::from_update(&u, Header::default());
        assert_eq!(
            (m.estimate_id, m.movements_used, m.last_segment_id),
            (3, 2, 9)
        );
        assert_eq!(m.used_segment_ids, [1, 4]);
        assert_eq!(m.excluded_segment_ids, [2, 9]);
        assert_eq!(m.excluded_reasons, ["poor fit", "inconsistent"]);
        assert_eq!(m.cost_names.len(), 7);
        assert_eq!(m.covariance.len(), 49);
        assert_eq!(m.condition, 5.0);
        assert_eq!(m.last_consistency_statistic, 7.5);
        assert_eq!(m.last_consistency_p_value, 1e-4);
        assert!(!m.last_consistent);
        // Nothing pooled, nothing tested: NaN and consistent.
        let m = SubjectWeights::from_update(&SubjectUpdate::empty(0, 0), Header::default());
        assert!(m.weights.is_empty() && m.condition.is_nan());
        assert!(m.last_consistency_statistic.is_nan() && m.last_consistency_p_value.is_nan());
        assert!(m.last_consistent);
    }
}
