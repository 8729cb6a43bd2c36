//! The node's person estimate: every segment result goes through the [`SubjectStage`]; each
//! update becomes a `SubjectWeights` message and, when it has pooled weights, a
//! `JointTrajectory` of the triggering movement reconstructed at those weights (the DOC of
//! the arm from the movement's fitted start posture over its duration).

use crate::arm::{ArmConfig, ArmDoc, CostTerm, DocSpec, NUM_COSTS};
use crate::ioc::pool::PoolError;
use crate::ioc::IocSettings;
use crate::ipm::{SolveStatus, Workspace};
use crate::msgs::{Duration, Header, JointTrajectory, JointTrajectoryPoint, SubjectWeights};
use crate::pipeline::outputs::stamp;
use crate::pipeline::{SegmentResult, SubjectStage, SubjectUpdate};
use std::collections::BTreeMap;

/// Start and end (absolute s) of every segment seen, to stamp and reconstruct updates
/// that are applied later than their segment arrived (segment-id order).
#[derive(Debug, Default)]
struct Spans(BTreeMap<u32, (f64, f64)>);

/// The subject stage and what the node needs to publish its updates.
pub struct SubjectPublisher {
    stage: SubjectStage,
    arm: ArmConfig,
    ioc: IocSettings,
    bar_x: f64,
    joint_names: [String; 2],
    frame_id: String,
    spans: Spans,
}

/// One update, ready to publish.
pub struct SubjectOutput {
    pub update: SubjectUpdate,
    pub weights: SubjectWeights,
    pub reconstruction: Option<JointTrajectory>,
}

impl SubjectPublisher {
    /// `ioc` carries the DOC solver (`ioc.ipm`) and grid (`ioc.nodes`) of the node.
    pub fn new(
        stage: SubjectStage,
        arm: ArmConfig,
        ioc: IocSettings,
        bar_x: f64,
        joint_names: [String; 2],
        frame_id: String,
    ) -> Self {
        Self {
            stage,
            arm,
            ioc,
            bar_x,
            joint_names,
            frame_id,
            spans: Spans::default(),
        }
    }

    /// Hands one result over; the updates it made applicable, in segment-id order.
    pub fn push(&mut self, result: &SegmentResult) -> Result<Vec<SubjectOutput>, PoolError> {
        self.spans
            .0
            .insert(result.report.id, (result.start, result.end));
        let updates = self.stage.push(result)?;
        Ok(updates.into_iter().map(|u| self.output(u)).collect())
    }

    /// End of the stream: the updates still waiting.
    pub fn finish(&mut self) -> Vec<SubjectOutput> {
        let updates = self.stage.finish();
        updates.into_iter().map(|u| self.output(u)).collect()
    }

    /// `~/reset_subject`: a new estimate; the update to publish (no reconstruction).
    pub fn reset(&mut self, now: f64) -> SubjectOutput {
        let update = self.stage.reset();
        let weights = SubjectWeights::from_update(&update, Header::new(stamp(now), &self.frame_id));
        SubjectOutput {
            update,
            weights,
            reconstruction: None,
        }
    }

    fn output(&self, update: SubjectUpdate) -> SubjectOutput {
        let span = self.spans.0.get(&update.last_segment_id).copied();
        let end = span.map_or(0.0, |s| s.1);
        let weights = SubjectWeights::from_update(&update, Header::new(stamp(end), &self.frame_id));
        let reconstruction = span.and_then(|s| self.reconstruct(&update, s));
        SubjectOutput {
            update,
            weights,
            reconstruction,
        }
    }

    /// The triggering movement at the pooled weights: `None` without pooled weights, without
    /// its fitted start posture (it was not pooled) or when the DOC is not solved.
    fn reconstruct(&self, update: &SubjectUpdate, span: (f64, f64)) -> Option<JointTrajectory> {
        if !update.has_estimate() {
            return None;
        }
        let q_init = *update.q0.get(&update.last_segment_id)?;
        let mut w = [0.0; NUM_COSTS];
        for c in CostTerm::ALL {
            let k = update.cost_names.iter().position(|n| n == c.name())?;
            w[c.index()] = *update.weights.get(k)?;
        }
        let spec = DocSpec {
            q_init,
            bar_x: self.bar_x,
            duration: span.1 - span.0,
            nodes: self.ioc.nodes,
            weights: w,
            final_rest: true,
        };
        let doc = ArmDoc::new(&self.arm, &spec).ok()?;
        let mut ws = Workspace::new(&doc, &self.ioc.ipm).ok()?;
        let sol = ws.solve(&doc, None);
        if !matches!(sol.status, SolveStatus::Solved | SolveStatus::Acceptable) {
            return None;
        }
        let traj = doc.trajectory(&sol.x);
        let points = traj
            .q
            .iter()
            .zip(&traj.dq)
            .enumerate()
            .map(|(i, (q, dq))| JointTrajectoryPoint {
                positions: q.to_vec(),
                velocities: dq.to_vec(),
                accelerations: Vec::new(),
                effort: Vec::new(),
                time_from_start: Duration::from_secs_f64(i as f64 * traj.dt).unwrap_or_default(),
            })
            .collect();
        Some(JointTrajectory {
            header: Header::new(stamp(span.0), &self.frame_id),
            joint_names: self.joint_names.to_vec(),
            points,
        })
    }
}
