//! The box file as written (TOML, `format = 1`): serde types, unvalidated.
//! `validate` turns them into the model.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::{BOX_FORMAT_VERSION, DEFAULT_MAX_RULE_FIRINGS};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBox {
    #[serde(default = "default_format")]
    pub(super) format: u32,
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    #[serde(default = "default_max_rule_firings")]
    pub(super) max_rule_firings: u32,
    #[serde(default)]
    pub(super) variables: Vec<RawVariable>,
    #[serde(default)]
    pub(super) actions: Vec<RawAction>,
    #[serde(default)]
    pub(super) rules: Vec<RawRule>,
    #[serde(default)]
    pub(super) objects: Vec<RawObject>,
    #[serde(default)]
    pub(super) labels: Vec<RawLabel>,
}

fn default_format() -> u32 {
    BOX_FORMAT_VERSION
}

fn default_max_rule_firings() -> u32 {
    DEFAULT_MAX_RULE_FIRINGS
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawVariable {
    pub(super) name: String,
    pub(super) values: Vec<String>,
    pub(super) initial: String,
    #[serde(default)]
    pub(super) pulse: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAction {
    pub(super) name: String,
    pub(super) object: String,
    pub(super) phrase: String,
    pub(super) effect: RawEffect,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEffect {
    pub(super) cycle: Option<String>,
    pub(super) set: Option<BTreeMap<String, String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRule {
    pub(super) name: Option<String>,
    #[serde(default)]
    pub(super) when: BTreeMap<String, String>,
    #[serde(default)]
    pub(super) changed: Vec<String>,
    pub(super) then: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    pub(super) name: String,
    pub(super) location_mm: [f64; 3],
    #[serde(default)]
    pub(super) percepts: BTreeMap<String, String>,
    #[serde(default)]
    pub(super) state_percepts: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLabel {
    pub(super) name: String,
    pub(super) phrases: Option<Vec<String>>,
    pub(super) goal_phrases: Option<Vec<String>>,
    #[serde(default)]
    pub(super) when: BTreeMap<String, String>,
}
