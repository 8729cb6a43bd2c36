//! The messages the pipeline publishes (node) or records (replay).

use super::stream::{SegmentResult, Tally};
use crate::msgs::{
    CostWeights, DiagnosticArray, DiagnosticStatus, Duration, Header, JointTrajectory,
    JointTrajectoryPoint, KeyValue, Time,
};
use crate::segment::{DropKind, SegmenterStats};

/// A stream time in seconds as a message stamp (times that do not fit become zero).
pub fn stamp(t: f64) -> Time {
    Time::from_secs_f64(t).unwrap_or_default()
}

/// The `CostWeights` message of a result, stamped with the segment's end.
pub fn cost_weights(result: &SegmentResult, frame_id: &str) -> CostWeights {
    CostWeights::from_report(
        &result.report,
        Header::new(stamp(result.end), frame_id),
        stamp(result.start),
        stamp(result.end),
    )
}

/// The reconstructed movement as a `JointTrajectory` stamped with the segment's first
/// sample (the reconstruction's time 0, within half a sampling interval of the onset), or
/// `None` when the identification produced none.
pub fn trajectory(
    result: &SegmentResult,
    joint_names: &[String; 2],
    frame_id: &str,
) -> Option<JointTrajectory> {
    let rec = result.reconstruction.as_ref()?;
    rec.t.first()?;
    let points = rec
        .t
        .iter()
        .zip(&rec.q)
        .zip(&rec.dq)
        .map(|((&t, q), dq)| JointTrajectoryPoint {
            positions: q.to_vec(),
            velocities: dq.to_vec(),
            accelerations: Vec::new(),
            effort: Vec::new(),
            time_from_start: Duration::from_secs_f64(t).unwrap_or_default(),
        })
        .collect();
    Some(JointTrajectory {
        header: Header::new(
            stamp(result.observed_t.first().copied().unwrap_or(result.start)),
            frame_id,
        ),
        joint_names: joint_names.to_vec(),
        points,
    })
}

/// Everything the node reports in its diagnostics.
#[derive(Debug, Clone, Default)]
pub struct Health {
    pub tally: Tally,
    pub segmenter: SegmenterStats,
    pub messages: u64,
    pub queue_length: usize,
    pub queue_capacity: usize,
    /// Segments rejected because the queue was full.
    pub queue_overflows: u64,
    pub last_drop: Option<String>,
    /// The segmenter's current measured noise (deg), per joint of `joint_names`.
    pub noise_deg: Option<[f64; 2]>,
    pub joint_names: [String; 2],
}

/// One `DiagnosticStatus` named `<node>: identification` (`node_name` the fully qualified
/// name, e.g. `/left/rioc`, so nodes of several arms are told apart): WARN while the queue
/// is full or after segments were lost to it, ERROR when identifications failed, else OK.
/// Values include the segmenter's measured noise per joint (`noise_deg_<joint>`, "none"
/// until enough rest has been seen).
pub fn diagnostics(health: &Health, node_name: &str, now: f64) -> DiagnosticArray {
    let t = &health.tally;
    let (level, message) = if t.failed > 0 {
        (
            DiagnosticStatus::ERROR,
            format!("{} identifications failed", t.failed),
        )
    } else if health.queue_capacity > 0 && health.queue_length >= health.queue_capacity {
        (
            DiagnosticStatus::WARN,
            "identification queue full".to_string(),
        )
    } else if health.queue_overflows > 0 {
        (
            DiagnosticStatus::WARN,
            format!("{} segments rejected: queue full", health.queue_overflows),
        )
    } else {
        (DiagnosticStatus::OK, "ok".to_string())
    };
    let mut values = vec![
        KeyValue::new("queue_length", health.queue_length),
        KeyValue::new("queue_capacity", health.queue_capacity),
        KeyValue::new("segments_seen", health.segmenter.segments),
        KeyValue::new("segments_done", t.segments),
        KeyValue::new("identified", t.identified()),
        KeyValue::new("converged", t.converged),
        KeyValue::new("max_iterations", t.max_iterations),
        KeyValue::new("rejected", t.rejected),
        KeyValue::new("failed", t.failed),
        KeyValue::new("poor_fit", t.poor_fit),
        KeyValue::new("stalled", t.stalled),
        KeyValue::new("queue_overflows", health.queue_overflows),
        KeyValue::new(
            "last_solve_time_s",
            t.last_solve_time_s
                .map_or_else(|| "none".to_string(), |s| format!("{s:.4}")),
        ),
        KeyValue::new("messages", health.messages),
        KeyValue::new("messages_accepted", health.segmenter.accepted),
        KeyValue::new("messages_dropped", health.segmenter.dropped_total()),
    ];
    for kind in DropKind::ALL {
        let n = health.segmenter.dropped.get(&kind).copied().unwrap_or(0);
        values.push(KeyValue::new(format!("dropped_{}", kind.as_str()), n));
    }
    for (k, joint) in health.joint_names.iter().enumerate() {
        let key = if joint.is_empty() {
            format!("noise_deg_{k}")
        } else {
            format!("noise_deg_{joint}")
        };
        let value = health
            .noise_deg
            .map_or_else(|| "none".to_string(), |n| format!("{:.4}", n[k]));
        values.push(KeyValue::new(key, value));
    }
    values.push(KeyValue::new(
        "last_drop_reason",
        health.last_drop.as_deref().unwrap_or("none"),
    ));
    DiagnosticArray {
        header: Header::new(stamp(now), ""),
        status: vec![DiagnosticStatus {
            level,
            name: format!("{node_name}: identification"),
            message,
            hardware_id: node_name.to_string(),
            values,
        }],
    }
}
