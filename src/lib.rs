//! `rioc`: Riemannian inverse optimal control (RIOC) of human arm pointing movements.
//!
//! Layers, bottom up:
//! - [`nlp`]: the general nonlinear program interface `min f(x) s.t. c(x) = 0, xl <= x <= xu`.
//! - [`kkt`]: assembly and factorisation of the primal-dual KKT system behind a small trait.
//! - [`ipm`]: a primal-dual interior-point solver in the style of IPOPT.
//! - [`problems`]: a factory of test problems (Hock-Schittkowski) shared by tests and benches.
//! - [`arm`]: the planar two-link arm, its cost terms and the multiple-shooting pointing DOC.
//! - [`ioc`]: the Riemannian Jacobian, the RIOC outer loop and the bilevel baseline.
//! - [`report`]: the identification report shared by `rioc identify`, the replay and the node.
//! - [`msgs`]: ROS 2 message mirrors (CDR) of JointState, CostWeights, JointTrajectory, ...
//! - [`bag`]: rosbag2 MCAP reading and writing.
//! - [`segment`]: online segmentation of a joint stream into pointing movements.
//! - [`pipeline`]: joint states -> segments -> identification -> results, shared by the
//!   node and the replay (sans-IO stream, identifier, bounded queue, output messages).
//! - [`ros`]: the ROS 2 node on DDS and the rcl `--ros-args` / parameter conventions.
//! - [`replay`]: the node's pipeline on a recorded bag without ROS, `rioc play` and the
//!   replay figures.
//! - [`cli`]: the command-line front ends of every `rioc` subcommand.
//! - [`recording`]: synthetic multi-movement joint-state recordings (`rioc synth-bag`).

pub mod arm;
pub mod bag;
pub mod bench;
pub mod cli;
pub mod config;
pub mod ioc;
pub mod ipm;
pub mod kkt;
pub mod msgs;
pub mod nlp;
pub mod pipeline;
pub mod plot;
pub mod problems;
pub mod recording;
pub mod replay;
pub mod report;
pub mod ros;
pub mod segment;
