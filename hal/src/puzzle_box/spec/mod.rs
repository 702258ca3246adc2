//! The box file format (TOML), its validation, and the validated model.

//!
//! One concern a file: `raw` (the serde types of the file as written),
//! `validate` (raw → model, every index checked), `model` (the validated
//! [`BoxSpec`] and its look-ups), `error` ([`BoxLoadError`]); this file loads.
//! The transition function lives in `sim`, the breadth-first planning over it
//! in `plan`.

use std::path::Path;
use std::sync::OnceLock;

/// The box file format version this crate reads (`format = 1`).
pub const BOX_FORMAT_VERSION: u32 = 1;

/// **\[decision\]** SGE-SPEC R10.2: default bound on rule firings within one
/// action (`max_rule_firings`), beyond which the action fails with
/// [`ActionError::RuleLoop`](crate::puzzle_box::ActionError::RuleLoop) instead of hanging.
pub const DEFAULT_MAX_RULE_FIRINGS: u32 = 64;

/// The paper's box file, embedded at build time.
pub const PAPER_BOX_TOML: &str = include_str!("../../../boxes/paper.toml");

/// The second, different box (two levers, a dial, a drawer, a chime).
pub const LEVER_BOX_TOML: &str = include_str!("../../../boxes/lever.toml");

mod error;
mod model;
mod raw;
mod validate;

pub use error::BoxLoadError;
pub(in crate::puzzle_box) use model::bindings_hold;
pub use model::{
    ActionSpec, Binding, BoxSpec, Effect, LabelSpec, ObjectSpec, PerceptSource, PerceptSpec,
    RuleSpec, StateMatcher, VariableSpec,
};

use raw::RawBox;
use validate::validate;

impl BoxSpec {
    /// Parses and validates a box description (format: `hal/boxes/README.md`).
    pub fn from_toml_str(text: &str) -> Result<BoxSpec, BoxLoadError> {
        Self::from_toml_str_at(text, "<string>")
    }

    /// Reads, parses and validates a box file.
    pub fn load(path: impl AsRef<Path>) -> Result<BoxSpec, BoxLoadError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| BoxLoadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str_at(&text, &path.display().to_string())
    }

    /// The paper's puzzle box (`hal/boxes/paper.toml`, embedded).
    pub fn paper() -> BoxSpec {
        static PAPER: OnceLock<BoxSpec> = OnceLock::new();
        PAPER
            .get_or_init(|| {
                #[allow(clippy::expect_used)] // Embedded at build time; a unit test loads it.
                BoxSpec::from_toml_str_at(PAPER_BOX_TOML, "boxes/paper.toml")
                    .expect("the embedded boxes/paper.toml is valid")
            })
            .clone()
    }

    /// The lever cabinet (`hal/boxes/lever.toml`, embedded): a box unlike the
    /// paper's, to show the learner does not know the box.
    pub fn lever() -> BoxSpec {
        static LEVER: OnceLock<BoxSpec> = OnceLock::new();
        LEVER
            .get_or_init(|| {
                #[allow(clippy::expect_used)] // Embedded at build time; a unit test loads it.
                BoxSpec::from_toml_str_at(LEVER_BOX_TOML, "boxes/lever.toml")
                    .expect("the embedded boxes/lever.toml is valid")
            })
            .clone()
    }

    fn from_toml_str_at(text: &str, origin: &str) -> Result<BoxSpec, BoxLoadError> {
        let raw: RawBox = toml::from_str(text).map_err(|source| BoxLoadError::Toml {
            origin: origin.to_string(),
            source,
        })?;
        validate(raw)
    }
}
