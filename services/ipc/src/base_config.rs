//! The iceoryx2 config every sge process starts from, built in code.
//!
//! iceoryx2 0.10's `Config::global_config()` looks for
//! `config/iceoryx2.toml`, then `~/.config/iceoryx2/iceoryx2.toml`, then
//! `/etc/iceoryx2/iceoryx2.toml`, and when it finds none it logs a
//! three-line warning ("No config file was loaded, a config with default
//! values will be used.") before it uses the defaults. Every process of a
//! graph asked it, so every process log started with that warning, and
//! `sge bench` printed it once per process it started.
//!
//! [`base_config`] looks at the same three places itself and asks iceoryx2
//! only to read a file that exists (`Config::from_file`); without a file
//! it takes `Config::default()`. The global config is never asked for, so
//! the warning has no cause left. A file that exists but cannot be read is
//! not silent: it is logged (tracing, `warn`) with its path and reason, and
//! counted ([`config_file_errors`]); the defaults are used then, as
//! iceoryx2 itself would.
//!
//! # Examples
//!
//! ```
//! use std::path::PathBuf;
//! use sge_ipc::base_config::{load_from, ConfigSource};
//!
//! // No file in any of the places: the defaults, and nothing logged.
//! let (cfg, source) = load_from(&[PathBuf::from("/nonexistent/iceoryx2.toml")]);
//! assert_eq!(source, ConfigSource::Defaults);
//! assert_eq!(cfg.global.prefix.to_string(), "iox2_");
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use iceoryx2::config::{Config, ConfigCreationError};
use iceoryx2::prelude::FilePath;

/// Where the base config came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConfigSource {
    /// No config file exists in any place looked at: iceoryx2's defaults.
    Defaults,
    /// This file was read.
    File(PathBuf),
}

/// A config file exists but could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "iceoryx2 config file {path} is not usable ({reason}); the defaults are used: fix or remove the file"
)]
pub struct ConfigFileError {
    /// The file.
    pub path: PathBuf,
    /// iceoryx2's reason (`ConfigCreationError`).
    pub reason: String,
}

static CONFIG_FILE_ERRORS: AtomicU64 = AtomicU64::new(0);

/// How many config files this process found but could not use.
pub fn config_file_errors() -> u64 {
    CONFIG_FILE_ERRORS.load(Ordering::Relaxed)
}

/// The places iceoryx2 0.10 looks for its config file, in its order: the
/// project-local `config/iceoryx2.toml` (relative to the working folder),
/// the user's `<home>/.config/iceoryx2/iceoryx2.toml` (home from the
/// password database, as iceoryx2 does), `/etc/iceoryx2/iceoryx2.toml`.
pub fn candidate_files() -> Vec<PathBuf> {
    let mut files = vec![PathBuf::from("config/iceoryx2.toml")];
    if let Ok(user) = iceoryx2_bb_posix::user::User::from_self() {
        if let Some(details) = user.details() {
            let dir = details.config_dir().to_string();
            files.push(Path::new(&dir).join("iceoryx2").join("iceoryx2.toml"));
        }
    }
    files.push(PathBuf::from("/etc/iceoryx2/iceoryx2.toml"));
    files
}

/// Reads the first of `candidates` that exists, else the defaults. A file
/// that exists but is unusable is logged, counted, and skipped (the next
/// candidate is tried, as iceoryx2 does).
pub fn load_from(candidates: &[PathBuf]) -> (Config, ConfigSource) {
    for path in candidates {
        if !path.exists() {
            continue;
        }
        match read_file(path) {
            Ok(cfg) => return (cfg, ConfigSource::File(path.clone())),
            Err(e) => {
                CONFIG_FILE_ERRORS.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("{e}");
            }
        }
    }
    (Config::default(), ConfigSource::Defaults)
}

fn read_file(path: &Path) -> Result<Config, ConfigFileError> {
    let err = |reason: String| ConfigFileError {
        path: path.to_path_buf(),
        reason,
    };
    let text = path
        .to_str()
        .ok_or_else(|| err("the path is not UTF-8".into()))?;
    let file_path = FilePath::try_from(text).map_err(|e| err(format!("invalid path: {e:?}")))?;
    Config::from_file(&file_path).map_err(|e: ConfigCreationError| err(format!("{e:?}")))
}

/// The base config of this process, read once ([`load_from`] of
/// [`candidate_files`]); [`Prefix::config`](crate::Prefix::config) sets
/// its `global.prefix`.
pub fn base_config() -> &'static Config {
    static BASE: OnceLock<Config> = OnceLock::new();
    BASE.get_or_init(|| load_from(&candidate_files()).0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sge-ipc-cfg-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_file_that_exists_is_read() {
        let dir = temp("read");
        let file = dir.join("iceoryx2.toml");
        std::fs::write(&file, "[global]\nprefix = \"from_file_\"\n").unwrap();
        let (cfg, source) = load_from(&[dir.join("missing.toml"), file.clone()]);
        assert_eq!(source, ConfigSource::File(file));
        assert_eq!(cfg.global.prefix.to_string(), "from_file_");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_broken_file_is_counted_and_the_defaults_used() {
        let dir = temp("broken");
        let file = dir.join("iceoryx2.toml");
        std::fs::write(&file, "[global\nprefix = ").unwrap();
        let before = config_file_errors();
        let (cfg, source) = load_from(std::slice::from_ref(&file));
        assert_eq!(source, ConfigSource::Defaults);
        assert_eq!(cfg.global.prefix.to_string(), "iox2_");
        assert_eq!(config_file_errors(), before + 1);
        let e = read_file(&file).unwrap_err();
        assert!(e.to_string().contains("not usable"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn candidates_follow_iceoryx2s_order() {
        let c = candidate_files();
        assert_eq!(c[0], PathBuf::from("config/iceoryx2.toml"));
        assert_eq!(
            c.last().unwrap(),
            &PathBuf::from("/etc/iceoryx2/iceoryx2.toml")
        );
    }
}
