//! `rioc config print [arm|node]`: the built-in configuration files, for editing.

use crate::config::{BUILTIN_ARM_YAML, BUILTIN_NODE_YAML};
use std::io::Write;

/// `rioc config` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ConfigCommand {
    /// Write a built-in configuration file (the defaults) to standard output. The node
    /// file's `arm_config: arm.yaml` is relative to the node file: save both in one folder
    /// (`rioc config print arm > arm.yaml; rioc config print node > node.yaml`).
    Print {
        /// Which file: `arm` (config/arm.yaml) or `node` (config/node.yaml).
        #[arg(value_enum, default_value_t = Which::Arm)]
        which: Which,
    },
}

/// A built-in configuration file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Which {
    /// config/arm.yaml: arm, limits, cost scales, DOC solver, identification.
    Arm,
    /// config/node.yaml: the node's ROS parameters.
    Node,
}

/// The text of a built-in file.
pub fn text(which: Which) -> &'static str {
    match which {
        Which::Arm => BUILTIN_ARM_YAML,
        Which::Node => BUILTIN_NODE_YAML,
    }
}

/// Runs `rioc config`.
pub fn run(command: &ConfigCommand) -> anyhow::Result<()> {
    match command {
        ConfigCommand::Print { which } => {
            let mut out = std::io::stdout().lock();
            out.write_all(text(*which).as_bytes())?;
            out.flush()?;
            Ok(())
        }
    }
}
