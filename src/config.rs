//! The configuration file: one YAML document with sections owned by the layers that use them
//! (`arm`, `limits`, `costs` by [`crate::arm`], `solver` by [`crate::ipm`], ...). Every
//! section is parsed by its owner, which rejects unknown fields and names the bad one.

use crate::ipm::IpmSettings;
use std::path::Path;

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
}

/// Reads one top-level section of a YAML config file into `T` (defaults when absent).
pub fn load_section<T>(path: &Path, section: &str) -> Result<T, ConfigFileError>
where
    T: serde::de::DeserializeOwned + Default,
{
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
        path: shown.clone(),
        source,
    })?;
    section_from_str(&text, section).map_err(|message| ConfigFileError::Section {
        path: shown,
        section: section.to_string(),
        message,
    })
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

/// The `solver` section, validated.
pub fn load_solver_settings(path: &Path) -> Result<IpmSettings, ConfigFileError> {
    let s: IpmSettings = load_section(path, "solver")?;
    s.validate().map_err(|e| ConfigFileError::Section {
        path: path.display().to_string(),
        section: "solver".into(),
        message: e.to_string(),
    })?;
    Ok(s)
}
