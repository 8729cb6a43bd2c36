//! Resolving a bag path: a single `.mcap` file, or a rosbag2 folder whose `metadata.yaml`
//! lists its storage files.

use super::BagError;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Debug, Deserialize)]
struct BagInfo {
    #[serde(default)]
    storage_identifier: Option<String>,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_mode: Option<String>,
    #[serde(default)]
    compression_format: Option<String>,
}

/// The storage files of a bag, in the order to read them.
pub fn resolve(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    let meta = std::fs::metadata(path).map_err(|e| BagError::io(path, e))?;
    if !meta.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let yaml_path = path.join("metadata.yaml");
    if !yaml_path.is_file() {
        return Err(BagError::NoMetadata {
            path: path.to_path_buf(),
            mcap_files: mcap_files_in(path),
        });
    }
    let text = std::fs::read_to_string(&yaml_path).map_err(|e| BagError::io(&yaml_path, e))?;
    files_from_metadata(path, &text)
}

fn bad(path: &Path, detail: impl Into<String>) -> BagError {
    BagError::BadMetadata {
        path: path.join("metadata.yaml"),
        detail: detail.into(),
    }
}

/// The file list of a `metadata.yaml` text for the bag folder `dir`.
pub fn files_from_metadata(dir: &Path, text: &str) -> Result<Vec<PathBuf>, BagError> {
    let parsed: MetadataFile = serde_yaml::from_str(text).map_err(|e| bad(dir, e.to_string()))?;
    let info = parsed.rosbag2_bagfile_information;
    if let Some(storage) = info.storage_identifier.as_deref() {
        if !storage.is_empty() && storage != "mcap" {
            return Err(BagError::Unsupported {
                path: dir.to_path_buf(),
                detail: format!("storage '{storage}' (only 'mcap' bags are read)"),
            });
        }
    }
    let mode = info.compression_mode.as_deref().unwrap_or("");
    if mode.eq_ignore_ascii_case("file") {
        let format = info.compression_format.as_deref().unwrap_or("?");
        return Err(BagError::Unsupported {
            path: dir.to_path_buf(),
            detail: format!(
                "whole-file {format} compression (record with message compression or \
                 decompress the files first)"
            ),
        });
    }
    if info.relative_file_paths.is_empty() {
        return Err(bad(dir, "relative_file_paths is empty"));
    }
    info.relative_file_paths
        .iter()
        .map(|rel| {
            let direct = dir.join(rel);
            // Old rosbag2 versions prefixed the paths with the bag folder's own name.
            let prefixed = dir.parent().map(|p| p.join(rel));
            match prefixed {
                Some(p) if !direct.exists() && p.is_file() => Ok(p),
                _ if direct.is_file() => Ok(direct),
                _ => Err(bad(dir, format!("listed file '{rel}' does not exist"))),
            }
        })
        .collect()
}

fn mcap_files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".mcap"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}
