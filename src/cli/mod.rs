//! Command-line front ends of the `rioc` binary, one module per subcommand: `rioc doc`,
//! `rioc identify`, `rioc synth`, `rioc bench`, and `rioc node` / `replay` / `play` ([`node`]). Each command is a clap `Args` struct
//! and a `run` function; the binary (src/main.rs) only dispatches.

pub mod args;
pub mod bench;
pub mod doc;
pub mod identify;
pub mod node;
pub mod synth;

use crate::arm::ArmConfig;
use crate::config::{load_arm_setup, ArmSetup};
use crate::ioc::IocSettings;
use std::path::Path;

/// The shipped configuration file, relative to the repository root. Commands take
/// `--config FILE`; without it they use the compiled-in copy of this file.
pub const DEFAULT_CONFIG: &str = "config/arm.yaml";

/// Loads the arm (sections `arm`, `limits`, `costs`) and the identification settings
/// (section `ioc`, its DOC solver from section `solver`) from one YAML configuration file.
pub fn load_config(path: &Path) -> anyhow::Result<(ArmConfig, IocSettings)> {
    let setup = load_arm_setup(Some(path))?;
    Ok((setup.arm, setup.ioc))
}

/// [`load_config`] of `--config FILE`, or of the built-in config without it.
pub fn load_setup(path: Option<&Path>) -> anyhow::Result<ArmSetup> {
    Ok(load_arm_setup(path)?)
}

/// Parses one finite number (a clap value parser).
pub fn parse_finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{s}` is not finite"))
    }
}

/// Parses a finite number > 0 (a clap value parser).
pub fn parse_positive(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be > 0, got {v}"))
    }
}

/// Parses a finite number >= 0 (a clap value parser).
pub fn parse_nonnegative(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be >= 0, got {v}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_lists_are_checked() {
        assert_eq!(parse_finite(" -1.4"), Ok(-1.4));
        assert!(parse_finite("x").unwrap_err().contains("not a number"));
        assert!(parse_finite("nan").unwrap_err().contains("not finite"));
        assert!(parse_positive("0").unwrap_err().contains("> 0"));
        assert!(parse_nonnegative("-1").unwrap_err().contains(">= 0"));
        assert_eq!(parse_nonnegative("0.5"), Ok(0.5));
    }
}
