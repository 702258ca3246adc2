//! The files and names a researcher's command takes: a puzzle box, a
//! learner configuration, a teacher style; each error names the file and
//! what to do.

use std::path::{Path, PathBuf};

use sge_hal::puzzle_box::{BoxLoadError, BoxSpec};
use sge_learner::config::ConfigLoadError;
use sge_learner::LearnerConfig;
use sge_sim_teacher::TeacherStyle;

/// A box or learner configuration file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The box file.
    #[error("cannot load the box file {path}: {source} (the format: hal/boxes/README.md)")]
    Box {
        /// The file.
        path: PathBuf,
        /// Why.
        source: Box<BoxLoadError>,
    },
    /// The learner configuration file could not be read.
    #[error("cannot read the learner config {path}: {source}")]
    ConfigRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The learner configuration file does not hold a configuration.
    #[error("cannot load the learner config {path}: {source} (every field of LearnerConfig: docs/learner.md)")]
    Config {
        /// The file.
        path: PathBuf,
        /// Why.
        source: ConfigLoadError,
    },
}

/// The box of `--box`, or the paper's box.
///
/// # Errors
/// [`InputError::Box`].
pub fn load_box(path: Option<&Path>) -> Result<BoxSpec, InputError> {
    match path {
        Some(p) => BoxSpec::load(p).map_err(|source| InputError::Box {
            path: p.to_path_buf(),
            source: Box::new(source),
        }),
        None => Ok(BoxSpec::paper()),
    }
}

/// The learner configuration of `--config`, or the defaults.
///
/// # Errors
/// [`InputError::Config`].
pub fn load_config(path: Option<&Path>) -> Result<LearnerConfig, InputError> {
    match path {
        Some(p) => LearnerConfig::load(p).map_err(|source| InputError::Config {
            path: p.to_path_buf(),
            source,
        }),
        None => Ok(LearnerConfig::default()),
    }
}

/// `base` overlaid by the fields the file `path` sets.
///
/// # Errors
/// [`InputError::ConfigRead`] or [`InputError::Config`].
pub fn overlay_config(base: LearnerConfig, path: &Path) -> Result<LearnerConfig, InputError> {
    let text = std::fs::read_to_string(path).map_err(|source| InputError::ConfigRead {
        path: path.to_path_buf(),
        source,
    })?;
    base.overlay_toml_str(&text)
        .map_err(|source| InputError::Config {
            path: path.to_path_buf(),
            source,
        })
}

/// `--teacher`: one of [`TeacherStyle::names`].
pub fn teacher_style() -> impl clap::builder::TypedValueParser<Value = TeacherStyle> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(TeacherStyle::names())
        .try_map(|name| name.parse::<TeacherStyle>())
}
