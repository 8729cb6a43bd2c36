//! The pipeline shared by the ROS node and the replay harness: joint states in, one
//! [`SegmentResult`] per detected movement out.
//!
//! [`Pipeline`] is synchronous and sans-IO: it turns messages into samples, runs the
//! [`Segmenter`], answers rejected segments at once and hands pointing movements out as
//! [`Work::Identify`]. Who runs the identification (in line for the replay, a bounded queue
//! on tokio's blocking pool for the node) is the caller's business; [`Pipeline::complete`]
//! turns an identification into the result with the segment's id and times.

use crate::msgs::JointState;
use crate::report::{Method, SegmentReport, SegmentSpan, SegmentStatus};
use crate::segment::{
    DropReason, JointInput, PointingTarget, RestPosture, Segment, Segmenter, SegmenterSettings,
    SegmenterStats, SettingsError, Verdict,
};

/// A reconstructed (optimal) movement: times in seconds from the segment's onset (the first
/// point is at 0), angles (rad) and velocities (rad/s) of the two joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstructed {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    pub dq: Vec<[f64; 2]>,
}

/// What an identifier returns for one segment; its report carries the span it was given.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    pub report: SegmentReport,
    pub reconstruction: Option<Reconstructed>,
}

/// Identifies the cost weights of one pointing movement. Must not panic; failures are a
/// `Failed` status with a reason. `span` (the segment's id and its times on the report's
/// clock, see [`span`]) goes into the report as is.
pub trait SegmentIdentifier: Send + Sync {
    fn method(&self) -> Method;
    fn identify(&self, segment: &Segment, span: SegmentSpan) -> Identified;
}

/// The report span of `segment`: its id, and its times in seconds from `origin` (the
/// pipeline's first message; the segment's own start when unknown).
pub fn span(origin: Option<f64>, segment: &Segment) -> SegmentSpan {
    let origin = origin.unwrap_or(segment.start);
    SegmentSpan {
        id: segment.id,
        start: segment.start - origin,
        end: segment.end - origin,
    }
}

/// The final answer for one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentResult {
    /// Report with `start`/`end` in seconds from the pipeline's time origin.
    pub report: SegmentReport,
    /// Absolute onset and offset (stream seconds), for message stamps.
    pub start: f64,
    pub end: f64,
    pub reconstruction: Option<Reconstructed>,
    /// The observed samples of the segment (stream seconds, rad).
    pub observed_t: Vec<f64>,
    pub observed_q: Vec<[f64; 2]>,
    /// The rest before the onset (the pooled estimate's start-posture prior).
    pub rest_before: Option<RestPosture>,
    /// The segmenter's measured noise per joint (deg) when the segment closed.
    pub noise_deg: [f64; 2],
    /// Samples of the rests around the movement (for fitting its timing when pooled).
    pub rests: RestSamples,
}

/// The samples of the rests around a movement (stream seconds, rad): the tail of the rest
/// before the onset and the rest after the offset. Empty when unknown (then the pooled
/// estimate takes the segment's first and last samples as the movement's start and end).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RestSamples {
    pub before_t: Vec<f64>,
    pub before_q: Vec<[f64; 2]>,
    pub after_t: Vec<f64>,
    pub after_q: Vec<[f64; 2]>,
}

impl RestSamples {
    pub fn is_empty(&self) -> bool {
        self.before_t.is_empty() && self.after_t.is_empty()
    }
}

/// What to do with a completed segment.
#[derive(Debug, Clone, PartialEq)]
pub enum Work {
    /// Already answered (rejected by the segmenter).
    Done(SegmentResult),
    /// A pointing movement to identify.
    Identify(Segment),
}

/// Counters of results, for diagnostics and the replay summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    pub segments: u64,
    pub converged: u64,
    pub max_iterations: u64,
    pub failed: u64,
    pub rejected: u64,
    pub poor_fit: u64,
    pub stalled: u64,
    /// Solve time of the latest identified segment (s).
    pub last_solve_time_s: Option<f64>,
}

impl Tally {
    pub fn record(&mut self, result: &SegmentResult) {
        self.segments += 1;
        match result.report.status {
            SegmentStatus::Converged => self.converged += 1,
            SegmentStatus::MaxIterations => self.max_iterations += 1,
            SegmentStatus::Failed => self.failed += 1,
            SegmentStatus::Rejected => self.rejected += 1,
            SegmentStatus::PoorFit => self.poor_fit += 1,
            SegmentStatus::Stalled => self.stalled += 1,
        }
        if result.report.status != SegmentStatus::Rejected {
            self.last_solve_time_s = Some(result.report.solve_time_s);
        }
    }

    /// Segments that got weights (converged, stopped on a budget, stalled or a poor fit).
    pub fn identified(&self) -> u64 {
        self.converged + self.max_iterations + self.stalled + self.poor_fit
    }
}

/// The sans-IO front of the pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    segmenter: Segmenter,
    method: Method,
    origin: Option<f64>,
    messages: u64,
}

impl Pipeline {
    pub fn new(
        settings: SegmenterSettings,
        target: PointingTarget,
        method: Method,
    ) -> Result<Self, SettingsError> {
        Ok(Self {
            segmenter: Segmenter::new(settings, target)?,
            method,
            origin: None,
            messages: 0,
        })
    }

    /// Time of the first message (s); report times are relative to it.
    pub fn origin(&self) -> Option<f64> {
        self.origin
    }

    pub fn joint_names(&self) -> &[String; 2] {
        &self.segmenter.settings().joint_names
    }

    pub fn segmenter_stats(&self) -> &SegmenterStats {
        self.segmenter.stats()
    }

    /// The segmenter's current measured joint-angle noise (deg, `joint_names` order);
    /// `None` until enough rest has been seen.
    pub fn noise_deg(&self) -> Option<[f64; 2]> {
        self.segmenter.noise_deg()
    }

    /// Messages offered so far (accepted or dropped).
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Feeds one `JointState`. Its time is the header stamp, or `fallback_t` (receive or
    /// log time, seconds) when the stamp is zero. Returns why the message was dropped, if
    /// it was, and the work its segments need.
    pub fn push_joint_state(
        &mut self,
        msg: &JointState,
        fallback_t: f64,
    ) -> (Result<(), DropReason>, Vec<Work>) {
        let stamp = msg.header.stamp;
        let t = if stamp.sec == 0 && stamp.nanosec == 0 {
            fallback_t
        } else if stamp.nanosec >= 1_000_000_000 {
            f64::NAN
        } else {
            stamp.as_secs_f64()
        };
        let input = JointInput {
            t,
            names: &msg.name,
            position: &msg.position,
            velocity: &msg.velocity,
        };
        self.push(&input)
    }

    /// Feeds one sample (see [`Segmenter::push`]).
    pub fn push<S: AsRef<str>>(
        &mut self,
        input: &JointInput<'_, S>,
    ) -> (Result<(), DropReason>, Vec<Work>) {
        self.messages += 1;
        if self.origin.is_none() && input.t.is_finite() {
            self.origin = Some(input.t);
        }
        match self.segmenter.push(input) {
            Ok(segments) => (Ok(()), self.triage(segments)),
            Err(reason) => (Err(reason), Vec::new()),
        }
    }

    /// Ends the stream (see [`Segmenter::finish`]).
    pub fn finish(&mut self) -> Vec<Work> {
        let segments = self.segmenter.finish();
        self.triage(segments)
    }

    fn triage(&self, segments: Vec<Segment>) -> Vec<Work> {
        segments
            .into_iter()
            .map(|s| match &s.verdict {
                Verdict::Pointing => Work::Identify(s),
                Verdict::Rejected(reason) => {
                    let reason = reason.clone();
                    Work::Done(self.rejected(&s, reason))
                }
            })
            .collect()
    }

    /// A rejected result for `segment` (also used when the identification queue is full).
    pub fn rejected(&self, segment: &Segment, reason: String) -> SegmentResult {
        rejected(
            self.method,
            self.origin,
            segment,
            SegmentStatus::Rejected,
            reason,
        )
    }

    /// The report span of `segment` on this pipeline's clock.
    pub fn span(&self, segment: &Segment) -> SegmentSpan {
        span(self.origin, segment)
    }

    /// The result of an identification of `segment`.
    pub fn complete(&self, segment: &Segment, identified: Identified) -> SegmentResult {
        complete(segment, identified)
    }
}

/// A result without identification (`Rejected`, or `Failed` when the identification
/// crashed), its report built here.
pub fn rejected(
    method: Method,
    origin: Option<f64>,
    segment: &Segment,
    status: SegmentStatus,
    reason: String,
) -> SegmentResult {
    let report = SegmentReport::unidentified(span(origin, segment), method, status, reason);
    complete(
        segment,
        Identified {
            report,
            reconstruction: None,
        },
    )
}

/// The result of `segment` from its identification (whose report already has the span).
pub fn complete(segment: &Segment, identified: Identified) -> SegmentResult {
    SegmentResult {
        report: SegmentReport {
            continues: segment.continues,
            ..identified.report
        },
        start: segment.start,
        end: segment.end,
        reconstruction: identified.reconstruction,
        observed_t: segment.t.clone(),
        observed_q: segment.q.clone(),
        rest_before: segment.rest_before,
        noise_deg: segment.noise_deg,
        rests: RestSamples {
            before_t: segment.rest_before_t.clone(),
            before_q: segment.rest_before_q.clone(),
            after_t: segment.rest_after_t.clone(),
            after_q: segment.rest_after_q.clone(),
        },
    }
}
