//! The configuration files and their built-in defaults.
//!
//! The arm config (`config/arm.yaml`) is one YAML document with sections owned by the layers
//! that use them: `arm`, `limits`, `costs` by [`crate::arm`]; `solver` by [`crate::ipm`] —
//! the one place the DOC solver is configured, for every DOC rioc solves (`rioc doc`,
//! `synth`, and each DOC of an identification); `ioc` by [`crate::ioc`] (identification
//! budgets and tolerances, without the solver). Every section is parsed by its owner, which
//! rejects unknown fields and names the bad one.
//!
//! Both shipped files are compiled into the binary ([`BUILTIN_ARM_YAML`],
//! [`BUILTIN_NODE_YAML`]) and used when no file is given, so `rioc` runs from any
//! directory; `rioc config print arm|node` writes them out for editing.

use crate::arm::ArmConfig;
use crate::ioc::IocSettings;
use crate::ipm::IpmSettings;
use std::path::{Path, PathBuf};

/// The shipped `config/arm.yaml`, compiled in.
pub const BUILTIN_ARM_YAML: &str = include_str!("../config/arm.yaml");
/// The shipped `config/node.yaml`, compiled in.
pub const BUILTIN_NODE_YAML: &str = include_str!("../config/node.yaml");
/// How the built-in arm config is named in messages and reports.
pub const BUILTIN_ARM_NAME: &str = "built-in config/arm.yaml";
/// How the built-in node parameters are named in messages.
pub const BUILTIN_NODE_NAME: &str = "built-in config/node.yaml";

/// Errors reading a configuration section.
#[derive(Debug, thiserror::Error)]
pub enum ConfigFileError {
    #[error("cannot read config file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("config file {path}: section `{section}`: {message}")]
    Section {
        path: String,
        section: String,
        message: String,
    },
    #[error("config file {path}: {message}")]
    Arm { path: String, message: String },
}

/// The text of a config document and the name it goes by in messages.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigText {
    /// A file's path as given, or [`BUILTIN_ARM_NAME`].
    pub name: String,
    /// The file, `None` for the built-in text.
    pub path: Option<PathBuf>,
    pub text: String,
}

impl ConfigText {
    /// The arm config at `path`, or the built-in one when `None`.
    pub fn arm(path: Option<&Path>) -> Result<Self, ConfigFileError> {
        match path {
            None => Ok(Self {
                name: BUILTIN_ARM_NAME.to_string(),
                path: None,
                text: BUILTIN_ARM_YAML.to_string(),
            }),
            Some(p) => {
                let name = p.display().to_string();
                let text = std::fs::read_to_string(p).map_err(|source| ConfigFileError::Io {
                    path: name.clone(),
                    source,
                })?;
                Ok(Self {
                    name,
                    path: Some(p.to_path_buf()),
                    text,
                })
            }
        }
    }

    /// One top-level section into `T` (defaults when absent); errors name the document.
    pub fn section<T>(&self, section: &str) -> Result<T, ConfigFileError>
    where
        T: serde::de::DeserializeOwned + Default,
    {
        section_from_str(&self.text, section).map_err(|message| ConfigFileError::Section {
            path: self.name.clone(),
            section: section.to_string(),
            message,
        })
    }
}

/// Everything an arm config sets, validated: the arm, the DOC solver and the
/// identification settings (whose `ipm` is the `solver` section).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSetup {
    /// Where it came from (a path or [`BUILTIN_ARM_NAME`]), for messages and reports.
    pub source: String,
    pub arm: ArmConfig,
    pub solver: IpmSettings,
    pub ioc: IocSettings,
}

/// Loads the arm config at `path` (the built-in one when `None`).
pub fn load_arm_setup(path: Option<&Path>) -> Result<ArmSetup, ConfigFileError> {
    let doc = ConfigText::arm(path)?;
    let arm = ArmConfig::from_yaml_str(&doc.text).map_err(|e| ConfigFileError::Arm {
        path: doc.name.clone(),
        message: e.to_string(),
    })?;
    let solver = solver_settings(&doc)?;
    let mut ioc: IocSettings = doc.section("ioc")?;
    ioc.ipm = solver.clone();
    ioc.validate().map_err(|e| ConfigFileError::Section {
        path: doc.name.clone(),
        section: "ioc".into(),
        message: e.to_string(),
    })?;
    Ok(ArmSetup {
        source: doc.name,
        arm,
        solver,
        ioc,
    })
}

/// The `solver` section of `doc`, validated.
pub fn solver_settings(doc: &ConfigText) -> Result<IpmSettings, ConfigFileError> {
    let s: IpmSettings = doc.section("solver")?;
    s.validate().map_err(|e| ConfigFileError::Section {
        path: doc.name.clone(),
        section: "solver".into(),
        message: e.to_string(),
    })?;
    Ok(s)
}

/// Reads one top-level section of a YAML config file into `T` (defaults when absent).
pub fn load_section<T>(path: &Path, section: &str) -> Result<T, ConfigFileError>
where
    T: serde::de::DeserializeOwned + Default,
{
    ConfigText::arm(Some(path))?.section(section)
}

/// Parses one top-level section of a YAML document (defaults when absent).
pub fn section_from_str<T>(text: &str, section: &str) -> Result<T, String>
where
    T: serde::de::DeserializeOwned + Default,
{
    let doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| e.to_string())?;
    match doc.get(section) {
        None | Some(serde_yaml::Value::Null) => Ok(T::default()),
        Some(v) => serde_yaml::from_value(v.clone()).map_err(|e| e.to_string()),
    }
}

/// The `solver` section of the file at `path`, validated.
pub fn load_solver_settings(path: &Path) -> Result<IpmSettings, ConfigFileError> {
    solver_settings(&ConfigText::arm(Some(path))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_config_is_the_code_defaults() {
        let setup = load_arm_setup(None).expect("built-in arm config");
        assert_eq!(setup.source, BUILTIN_ARM_NAME);
        assert_eq!(setup.arm, ArmConfig::default());
        // The one place of the DOC solver settings: the `solver` section, equal to the
        // identification's default solver.
        assert_eq!(setup.solver, IocSettings::default().ipm);
        assert_eq!(setup.ioc, IocSettings::default());
    }

    #[test]
    fn errors_name_the_builtin_config() {
        let doc = ConfigText {
            name: BUILTIN_ARM_NAME.into(),
            path: None,
            text: "solver:\n  tol: [1\n".into(),
        };
        let e = solver_settings(&doc).expect_err("bad yaml").to_string();
        assert!(e.contains("built-in config/arm.yaml"), "{e}");
    }

    #[test]
    fn ioc_section_cannot_set_the_solver() {
        let text = "ioc:\n  ipm:\n    tol: 1.0e-6\n".to_string();
        let doc = ConfigText {
            name: "x.yaml".into(),
            path: None,
            text,
        };
        let e = doc.section::<IocSettings>("ioc").expect_err("ipm in ioc");
        assert!(e.to_string().contains("ipm"), "{e}");
    }
}
