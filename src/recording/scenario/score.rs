//! Scoring detections against labels: a detection matches a movement when their time
//! intervals overlap with an intersection-over-union above [`MIN_IOU`] (which makes
//! the match one-to-one), and the tallies of `rioc bench segment`.

use super::label::{Label, LabelKind};
use serde::Serialize;

/// A detection matches a movement when their intersection-over-union exceeds this. Above
/// 0.5 a detection can match at most one of two disjoint movements, so a detection that merges a
/// pointing movement with the return after it matches neither, and a movement split in two
/// matches at most one half.
pub const MIN_IOU: f64 = 0.5;

/// A detected segment, as the score sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    pub start: f64,
    pub end: f64,
    /// Accepted as a pointing movement (else rejected).
    pub pointing: bool,
}

/// What became of a labelled movement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Matched by a detection accepted as pointing.
    Pointing,
    /// Matched by a rejected detection.
    Rejected,
    /// No detection matches it.
    Missed,
}

impl Outcome {
    pub const ALL: [Outcome; 3] = [Outcome::Pointing, Outcome::Rejected, Outcome::Missed];

    fn index(self) -> usize {
        match self {
            Outcome::Pointing => 0,
            Outcome::Rejected => 1,
            Outcome::Missed => 2,
        }
    }
}

/// The matching of one session.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionScore {
    /// Per label: its outcome and the index of the detection that matched it.
    pub outcomes: Vec<(Outcome, Option<usize>)>,
    /// Indices of the detections that match no label.
    pub unmatched: Vec<usize>,
}

fn iou(a: (f64, f64), b: (f64, f64)) -> f64 {
    let inter = (a.1.min(b.1) - a.0.max(b.0)).max(0.0);
    let union = a.1.max(b.1) - a.0.min(b.0);
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Matches detections to labels: pairs with IoU > [`MIN_IOU`], best pairs first, each label
/// and detection used once.
pub fn match_session(labels: &[Label], detections: &[Detection]) -> SessionScore {
    let mut pairs = Vec::new();
    for (i, l) in labels.iter().enumerate() {
        for (j, d) in detections.iter().enumerate() {
            let v = iou((l.start, l.end), (d.start, d.end));
            if v > MIN_IOU {
                pairs.push((v, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut outcomes = vec![(Outcome::Missed, None); labels.len()];
    let mut used = vec![false; detections.len()];
    for (_, i, j) in pairs {
        if outcomes[i].1.is_some() || used[j] {
            continue;
        }
        used[j] = true;
        let o = if detections[j].pointing {
            Outcome::Pointing
        } else {
            Outcome::Rejected
        };
        outcomes[i] = (o, Some(j));
    }
    let unmatched = (0..detections.len()).filter(|&j| !used[j]).collect();
    SessionScore {
        outcomes,
        unmatched,
    }
}

/// Row of the confusion matrix a label counts in.
fn row(l: &Label) -> usize {
    if l.ambiguous {
        return 3;
    }
    match l.kind {
        LabelKind::Pointing => 0,
        LabelKind::Return => 1,
        LabelKind::Other => 2,
    }
}

/// Names of the confusion rows and columns.
pub const ROWS: [&str; 4] = ["pointing", "return", "other", "ambiguous"];
pub const COLUMNS: [&str; 3] = ["detected_pointing", "detected_rejected", "missed"];

/// Counts over sessions.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    pub sessions: usize,
    /// Rows [`ROWS`] (ambiguous: returns and other movements ending 1-1.5 cm from the bar,
    /// out of the score), columns [`COLUMNS`].
    pub confusion: [[u64; 3]; 4],
    /// Detections that match no label, accepted and rejected.
    pub false_pointing: u64,
    pub false_rejected: u64,
    /// Signed boundary errors (detected - true, s) of the pointing movements detected as
    /// pointing.
    pub onset_error_s: Vec<f64>,
    pub offset_error_s: Vec<f64>,
    /// Time at rest in the sessions (s).
    pub rest_s: f64,
}

impl Tally {
    /// Adds one session's labels, detections and matching.
    pub fn add(&mut self, labels: &[Label], detections: &[Detection], score: &SessionScore) {
        self.sessions += 1;
        for (l, &(o, j)) in labels.iter().zip(&score.outcomes) {
            self.confusion[row(l)][o.index()] += 1;
            if let (LabelKind::Pointing, Outcome::Pointing, Some(j)) = (l.kind, o, j) {
                self.onset_error_s.push(detections[j].start - l.start);
                self.offset_error_s.push(detections[j].end - l.end);
            }
        }
        for &j in &score.unmatched {
            if detections[j].pointing {
                self.false_pointing += 1;
            } else {
                self.false_rejected += 1;
            }
        }
    }

    pub fn merge(&mut self, other: &Tally) {
        self.sessions += other.sessions;
        for (a, b) in self.confusion.iter_mut().zip(&other.confusion) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self.false_pointing += other.false_pointing;
        self.false_rejected += other.false_rejected;
        self.onset_error_s.extend_from_slice(&other.onset_error_s);
        self.offset_error_s.extend_from_slice(&other.offset_error_s);
        self.rest_s += other.rest_s;
    }

    /// Pointing movements in the score.
    pub fn pointing(&self) -> u64 {
        self.confusion[0].iter().sum()
    }

    /// Accepted detections that are not a pointing movement (ambiguous ones excluded).
    pub fn wrongly_accepted(&self) -> u64 {
        self.confusion[1][0] + self.confusion[2][0] + self.false_pointing
    }

    /// Share of the pointing movements detected and accepted; `None` without any.
    pub fn recall(&self) -> Option<f64> {
        let n = self.pointing();
        (n > 0).then(|| self.confusion[0][0] as f64 / n as f64)
    }

    /// Share of the accepted detections (ambiguous matches excluded) that are pointing
    /// movements; `None` without any accepted detection.
    pub fn precision(&self) -> Option<f64> {
        let tp = self.confusion[0][0];
        let all = tp + self.wrongly_accepted();
        (all > 0).then(|| tp as f64 / all as f64)
    }
}

/// Percentiles `[median, p90, max]` of `|v|` (nearest rank), `None` for no values.
pub fn abs_percentiles(v: &[f64]) -> Option<[f64; 3]> {
    if v.is_empty() {
        return None;
    }
    let mut a: Vec<f64> = v.iter().map(|x| x.abs()).collect();
    a.sort_by(f64::total_cmp);
    let rank = |p: f64| a[((p * a.len() as f64).ceil() as usize).clamp(1, a.len()) - 1];
    Some([rank(0.5), rank(0.9), a[a.len() - 1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_use_the_nearest_rank() {
        let v: Vec<f64> = (1..=10).map(|k| -(k as f64)).collect();
        assert_eq!(abs_percentiles(&v), Some([5.0, 9.0, 10.0]));
        assert_eq!(abs_percentiles(&[2.0]), Some([2.0, 2.0, 2.0]));
        assert_eq!(abs_percentiles(&[]), None);
    }

    #[test]
    fn iou_of_intervals() {
        assert_eq!(iou((0.0, 1.0), (0.0, 1.0)), 1.0);
        assert_eq!(iou((0.0, 1.0), (0.5, 1.5)), 0.5 / 1.5);
        assert_eq!(iou((0.0, 1.0), (2.0, 3.0)), 0.0);
    }
}
