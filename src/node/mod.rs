//! The ROS 2 node and the pipeline it shares with the replay harness.
//!
//! - [`pipeline`]: sans-IO joint states -> segments -> results, and the
//!   [`pipeline::SegmentIdentifier`] that identification plugs into.
//! - [`dispatch`]: the bounded identification queue on tokio's blocking pool (node).
//! - [`outputs`]: `CostWeights`, `JointTrajectory` and `DiagnosticArray` built from results.

pub mod dispatch;
pub mod outputs;
pub mod pipeline;

pub use dispatch::{Dispatcher, ShutdownSummary, Sink};
pub use pipeline::{
    Identified, Pipeline, Reconstructed, SegmentIdentifier, SegmentResult, Tally, Work,
};
pub mod cli;
pub mod figure;
pub mod identifier;
pub mod params;
pub mod play;
pub mod replay;
pub mod ros;
