//! Command-line front ends of the `rioc` binary, one module per subcommand: `rioc doc`,
//! `rioc identify`, `rioc synth` and `rioc bench ioc`. Each command is a clap `Args` struct
//! and a `run` function; the binary (src/main.rs) only dispatches.

pub mod args;
pub mod bench;
pub mod doc;
pub mod identify;
pub mod synth;

use crate::arm::ArmConfig;
use crate::ioc::IocSettings;
use anyhow::Context;
use std::path::Path;

/// Default configuration file, relative to the working directory.
pub const DEFAULT_CONFIG: &str = "config/arm.yaml";

/// Loads the arm (sections `arm`, `limits`, `costs`) and the identification settings
/// (optional section `ioc`, fields as [`IocSettings`], defaults for what is missing) from
/// one YAML configuration file.
pub fn load_config(path: &Path) -> anyhow::Result<(ArmConfig, IocSettings)> {
    let cfg = ArmConfig::load(path)?;
    let settings: IocSettings = crate::config::load_section(path, "ioc")?;
    settings
        .validate()
        .with_context(|| format!("config file {}: section `ioc`", path.display()))?;
    Ok((cfg, settings))
}

/// Parses `N` comma-separated finite numbers (a clap value parser).
pub fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} comma-separated numbers, got {} value(s)",
            parts.len()
        ));
    }
    let mut out = [0.0; N];
    for (i, (o, p)) in out.iter_mut().zip(&parts).enumerate() {
        let v: f64 = p
            .parse()
            .map_err(|_| format!("value {} (`{p}`) is not a number", i + 1))?;
        if !v.is_finite() {
            return Err(format!("value {} (`{p}`) is not finite", i + 1));
        }
        *o = v;
    }
    Ok(out)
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
        assert_eq!(parse_numbers::<2>("-1.4, 0.2"), Ok([-1.4, 0.2]));
        assert!(parse_numbers::<2>("1").unwrap_err().contains("expected 2"));
        assert!(parse_numbers::<2>("1,x")
            .unwrap_err()
            .contains("value 2 (`x`)"));
        assert!(parse_numbers::<2>("1,nan")
            .unwrap_err()
            .contains("not finite"));
        assert!(parse_positive("0").unwrap_err().contains("> 0"));
        assert!(parse_nonnegative("-1").unwrap_err().contains(">= 0"));
        assert_eq!(parse_nonnegative("0.5"), Ok(0.5));
    }
}
