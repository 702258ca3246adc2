//! The perception file as written (TOML): serde types, unvalidated.
//! `load` turns them into the rules.

use std::collections::BTreeMap;

use super::rules::Axis;

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileSpec {
    pub(super) format: u32,
    #[serde(default = "default_hold_ms")]
    pub(super) hold_ms: u64,
    #[serde(default)]
    pub(super) objects: Vec<ObjectFile>,
}

fn default_hold_ms() -> u64 {
    500
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObjectFile {
    pub(super) name: String,
    #[serde(default)]
    pub(super) body: Option<String>,
    #[serde(default)]
    pub(super) location_mm: Option<[f64; 3]>,
    #[serde(default)]
    pub(super) percepts: BTreeMap<String, String>,
    #[serde(default)]
    pub(super) classifiers: Vec<ClassifierFile>,
    #[serde(default)]
    pub(super) detection: Option<DetectionFile>,
    #[serde(default)]
    pub(super) sound: Option<SoundFile>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ClassifierFile {
    pub(super) percept: String,
    pub(super) axis: Axis,
    pub(super) margin: f64,
    pub(super) bins: Vec<BinFile>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BinFile {
    #[serde(default)]
    pub(super) below: Option<f64>,
    pub(super) value: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DetectionFile {
    pub(super) label: String,
    pub(super) percept: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SoundFile {
    pub(super) percept: String,
    pub(super) threshold_db: f32,
    pub(super) margin_db: f32,
    pub(super) above: String,
    pub(super) below: String,
}
