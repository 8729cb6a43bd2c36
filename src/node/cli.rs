//! Command-line front ends: `rioc node`, `rioc replay`, `rioc play`.

use super::identifier::IocIdentifier;
use super::params::{parse_ros_args, RosArgs};
use super::pipeline::Pipeline;
use super::replay::{replay, summary_table, ReplayOptions};
use crate::arm::ArmConfig;
use anyhow::Context as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The default parameter file, relative to the working directory.
pub const DEFAULT_PARAMS: &str = "config/node.yaml";

/// `rioc node [--ros-args -p NAME:=VALUE --params-file FILE -r FROM:=TO ...]`
#[derive(Debug, Clone, clap::Args)]
pub struct NodeArgs {
    /// ROS 2 arguments: `--ros-args` followed by -p, --params-file, -r, --log-level.
    /// Without --params-file, config/node.yaml is read when it exists.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    pub ros_args: Vec<String>,
}

/// `rioc replay BAG [--topic T] [--report FILE] [--record FILE] [--plot DIR]`
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// A rosbag2 `.mcap` file or a bag folder with metadata.yaml.
    pub bag: PathBuf,
    /// The sensor_msgs/JointState topic to replay.
    #[arg(long, default_value = "/joint_states")]
    pub topic: String,
    /// Write the identification report (JSON, one entry per segment) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Record the inputs and the outputs (CostWeights, JointTrajectory, diagnostics) as a
    /// rosbag2 MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Draw one SVG per identified segment into this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Node parameter file (ROS 2 format).
    #[arg(long, default_value = DEFAULT_PARAMS)]
    pub params_file: PathBuf,
    /// Override one parameter, NAME:=VALUE (as `-p` of `rioc node`), repeatable.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub params: Vec<String>,
}

/// `rioc play BAG [--rate R] [--topic T]`
#[derive(Debug, Clone, clap::Args)]
pub struct PlayArgs {
    /// A rosbag2 `.mcap` file or a bag folder with metadata.yaml.
    pub bag: PathBuf,
    /// Speed factor: 2 plays twice as fast as recorded.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// The sensor_msgs/JointState topic to publish (same name on DDS).
    #[arg(long, default_value = "/joint_states")]
    pub topic: String,
    /// Wait up to this many seconds for a subscriber before starting.
    #[arg(long, default_value_t = 5.0)]
    pub wait: f64,
}

fn domain_env() -> Option<String> {
    std::env::var("ROS_DOMAIN_ID").ok()
}

fn identifier(args: &RosArgs) -> anyhow::Result<IocIdentifier> {
    let p = &args.params;
    let config = ArmConfig::load(&p.arm_config)
        .with_context(|| format!("parameter arm_config = {}", p.arm_config.display()))?;
    Ok(IocIdentifier::new(config, p.ioc.clone(), p.bar_x, p.method).with_fit(p.fit.clone()))
}

pub fn run_node(args: &NodeArgs) -> anyhow::Result<()> {
    let ros = parse_ros_args(
        &args.ros_args,
        domain_env().as_deref(),
        Some(Path::new(DEFAULT_PARAMS)),
    )?;
    let id = identifier(&ros)?;
    let target = id.target();
    let summary = super::ros::run(ros, target, Arc::new(id))?;
    if summary.abandoned > 0 {
        eprintln!(
            "{} queued segments were reported unfinished at shutdown",
            summary.abandoned
        );
    }
    Ok(())
}

pub fn run_replay(args: &ReplayArgs) -> anyhow::Result<()> {
    let mut ros_args = vec!["--ros-args".to_string()];
    if args.params_file.exists() || args.params_file != Path::new(DEFAULT_PARAMS) {
        ros_args.push("--params-file".into());
        ros_args.push(args.params_file.display().to_string());
    }
    for p in &args.params {
        ros_args.push("-p".into());
        ros_args.push(p.clone());
    }
    let ros = parse_ros_args(&ros_args, None, None)?;
    let id = identifier(&ros)?;
    let pipeline = Pipeline::new(ros.params.segmenter.clone(), id.target(), ros.params.method)?;
    let opts = ReplayOptions {
        topic: args.topic.clone(),
        record: args.record.clone(),
        cost_weights_topic: ros.topic("~/cost_weights")?,
        reconstruction_topic: ros.topic("~/reconstruction")?,
        diagnostics_topic: ros.topic("/diagnostics")?,
        frame_id: ros.params.frame_id.clone(),
        node_name: ros.node_name.clone(),
        progress: std::io::stderr().is_terminal(),
    };
    let outcome = replay(&args.bag, pipeline, &id, &opts)?;
    if let Some(d) = &outcome.damage {
        eprintln!("warning: the bag is damaged, replayed the messages before it: {d}");
    }
    for e in &outcome.drop_examples {
        eprintln!("dropped {e}");
    }
    print!("{}", summary_table(&outcome));
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&outcome.report())?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("writing the report {}", path.display()))?;
        println!("report: {}", path.display());
    }
    if let Some(path) = &args.record {
        println!("recording: {}", path.display());
    }
    if let Some(dir) = &args.plot {
        let files = super::figure::write_all(
            dir,
            &outcome.results,
            ros.params.segmenter.joint_names.clone(),
        )?;
        println!("{} figures in {}", files, dir.display());
    }
    Ok(())
}

pub fn run_play(args: &PlayArgs) -> anyhow::Result<()> {
    let domain = parse_ros_args(&[], domain_env().as_deref(), None)?.domain_id;
    if !(args.wait.is_finite() && args.wait >= 0.0) {
        anyhow::bail!("--wait {}: must be a number of seconds >= 0", args.wait);
    }
    let s = super::play::play(
        &args.bag,
        &args.topic,
        args.rate,
        domain,
        std::time::Duration::from_secs_f64(args.wait),
    )?;
    println!(
        "published {} messages on {} in {:.2} s{}",
        s.published,
        args.topic,
        s.duration_s,
        if s.failed > 0 {
            format!(" ({} failed)", s.failed)
        } else {
            String::new()
        }
    );
    Ok(())
}
