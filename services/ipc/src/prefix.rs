//! The iceoryx2 "domain" of a process: the [`Prefix`] of every shared-memory
//! and file name (from `--prefix`, else env `SGE_IOX2_PREFIX`, else `sge_`),
//! the [`Config`] carrying it, and [`node`] to create a named node in it.
//!
//! # Examples
//!
//! ```
//! use sge_ipc::Prefix;
//!
//! // `--prefix` wins over the environment; without both, `sge_`.
//! let p = Prefix::resolve(Some("sge_lab_")).unwrap();
//! assert_eq!(p.as_str(), "sge_lab_");
//! assert_eq!(p.config().global.prefix.to_string(), "sge_lab_");
//! assert!(Prefix::new("bad/prefix").is_err());
//!
//! // Tests: a fresh prefix per test, files removed on drop.
//! let t = sge_ipc::TestPrefix::new();
//! assert!(t.prefix().as_str().starts_with("sge_t_"));
//! ```

use std::sync::atomic::{AtomicU32, Ordering};

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::*;

/// The environment variable read when no `--prefix` is given.
pub const PREFIX_ENV: &str = "SGE_IOX2_PREFIX";
/// The prefix when neither `--prefix` nor [`PREFIX_ENV`] is set.
pub const DEFAULT_PREFIX: &str = "sge_";

/// The iceoryx2 `global.prefix`: a valid file-name prefix of every
/// shared-memory segment and file a node creates. Processes with different
/// prefixes never see each other.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Prefix(String);

/// The longest prefix [`Prefix::new`] accepts. With at most 40 characters
/// no prefix can hold the 40-digit hash with which iceoryx2 names a
/// service's files, so the shapes of [`is_prefix_file`](crate::cleanup::is_prefix_file)
/// never mistake a longer prefix's file for a shorter one's.
pub const MAX_PREFIX_LEN: usize = 40;

/// A prefix that cannot be used: see [`Prefix::new`] for the rule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "invalid iceoryx2 prefix {prefix:?}: use 1 to 40 ASCII letters, digits, '_' or '-', \
     ending in '_' (e.g. `sge_` or `sge_lab_1_`)"
)]
pub struct PrefixError {
    /// The rejected prefix.
    pub prefix: String,
}

/// Whether `prefix` follows the rule of [`Prefix::new`].
fn is_valid(prefix: &str) -> bool {
    (1..=MAX_PREFIX_LEN).contains(&prefix.len())
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-'))
        && prefix.ends_with('_')
}

impl Prefix {
    /// Validates `prefix`: 1 to [`MAX_PREFIX_LEN`] ASCII letters, digits,
    /// `_` or `-`, ending in `_`.
    ///
    /// The rule keeps graphs apart: iceoryx2 names a node's files
    /// `<prefix><node id>.<kind>`, so without the final `_` the prefixes
    /// `x_1` and `x_12` would name different nodes' files alike
    /// (`x_1` + `2345.` and `x_12` + `345.`); with it (and no `.`), no
    /// file of one prefix has the shape of a file of another.
    ///
    /// # Errors
    /// [`PrefixError`] if the rule does not hold.
    pub fn new(prefix: &str) -> Result<Self, PrefixError> {
        if is_valid(prefix) && FileName::new(prefix.as_bytes()).is_ok() {
            Ok(Self(prefix.to_string()))
        } else {
            Err(PrefixError {
                prefix: prefix.to_string(),
            })
        }
    }

    /// The prefix a command uses when it is given none: env
    /// [`PREFIX_ENV`] if set and not empty, else [`DEFAULT_PREFIX`]; not
    /// validated (the command validates what it uses).
    pub fn default_text() -> String {
        std::env::var(PREFIX_ENV)
            .ok()
            .filter(|p| !p.is_empty())
            .unwrap_or_else(|| DEFAULT_PREFIX.into())
    }

    /// The prefix of a process: `arg` (the `--prefix` option) if given, else
    /// the environment variable [`PREFIX_ENV`] if set and not empty, else
    /// [`DEFAULT_PREFIX`].
    ///
    /// # Errors
    /// [`PrefixError`] if the chosen prefix is invalid.
    pub fn resolve(arg: Option<&str>) -> Result<Self, PrefixError> {
        match arg {
            Some(p) => Self::new(p),
            None => Self::new(&Self::default_text()),
        }
    }

    /// A prefix unique to this process and call: `sge_t_<pid>_<n>_`, for tests.
    pub fn unique_for_test() -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        Self(format!("sge_t_{}_{}_", std::process::id(), n))
    }

    /// The prefix text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The base config of this process
    /// ([`base_config`](crate::base_config::base_config): the first
    /// iceoryx2 config file that exists, else the defaults, built without
    /// asking iceoryx2 for its global config) with `global.prefix` set to
    /// this prefix.
    pub fn config(&self) -> Config {
        let mut cfg = crate::base_config::base_config().clone();
        // Validated in `new`; the fallback keeps this infallible.
        if let Ok(name) = FileName::new(self.0.as_bytes()) {
            cfg.global.prefix = name;
        }
        cfg
    }
}

impl core::fmt::Display for Prefix {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The iceoryx2 config of the domain `prefix` ([`Prefix::config`]).
///
/// # Errors
/// [`PrefixError`] if the prefix is invalid.
pub fn config_for(prefix: &str) -> Result<Config, PrefixError> {
    Ok(Prefix::new(prefix)?.config())
}

/// The content of `config/iceoryx2.toml` with which `iox2` (iceoryx2-cli
/// 0.10) sees the nodes and services of a graph with this prefix.
///
/// # Errors
/// [`PrefixError`] if the prefix is invalid.
pub fn iox2_config_toml(prefix: &str) -> Result<String, PrefixError> {
    let prefix = Prefix::new(prefix)?;
    Ok(format!(
        "# iceoryx2 config for the sge graph started with --prefix {prefix}\n\
         # Save as ./config/iceoryx2.toml (or ~/.config/iceoryx2/iceoryx2.toml)\n\
         # and run `iox2 node list` / `iox2 service list` from that folder.\n\
         # Every setting not given here keeps the iceoryx2 default.\n\
         [global]\n\
         prefix = \"{prefix}\"\n"
    ))
}

/// The iceoryx2 node of a service process (IPC service type).
pub type IpcNode = Node<ipc::Service>;

/// Creating a node failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeCreateError {
    /// The name is not a valid iceoryx2 node name.
    #[error("invalid node name {name:?}: use a short name such as `sge-core`")]
    InvalidName {
        /// The rejected name.
        name: String,
    },
    /// iceoryx2 could not create the node.
    #[error(
        "cannot create iceoryx2 node {name:?}: {source:?}; check that /dev/shm is writable and \
         remove stale files of this prefix (`sge_ipc::remove_stale_nodes`)"
    )]
    Create {
        /// The node name.
        name: String,
        /// The iceoryx2 error.
        source: NodeCreationFailure,
    },
}

/// Creates the node `name` (e.g. `"sge-core"`) in the domain of `cfg`.
///
/// The node uses iceoryx2's default signal handling: `node.wait(..)` returns
/// `Err(NodeWaitFailure::TerminationRequest)` after SIGINT/SIGTERM.
///
/// # Errors
/// [`NodeCreateError`] if the name is invalid or the node cannot be created.
pub fn node(name: &str, cfg: &Config) -> Result<IpcNode, NodeCreateError> {
    let node_name = NodeName::new(name).map_err(|_| NodeCreateError::InvalidName {
        name: name.to_string(),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(cfg)
        .create::<ipc::Service>()
        .map_err(|source| NodeCreateError::Create {
            name: name.to_string(),
            source,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_prefers_the_argument() {
        assert_eq!(Prefix::resolve(Some("sge_x_")).unwrap().as_str(), "sge_x_");
        assert!(Prefix::resolve(Some("a/b")).is_err());
        assert!(Prefix::new("").is_err());
    }

    #[test]
    fn prefixes_are_validated() {
        for ok in [
            "sge_",
            "sge_st_123_x_",
            "a_",
            "A-b_c_1_",
            &format!("{}_", "x".repeat(39)),
        ] {
            assert!(Prefix::new(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "_x",
            "a/b_",
            "a b_",
            ".hidden_",
            "a.b_",
            "ü_",
            "x_1",
            "sge",
            &"x_".repeat(21),
        ] {
            let e = Prefix::new(bad).unwrap_err();
            assert_eq!(e.prefix, bad);
            assert!(e.to_string().contains("ending in '_'"), "{e}");
        }
        assert!(config_for("x_1").is_err());
        let toml = iox2_config_toml("demo_").unwrap();
        assert!(toml.contains("prefix = \"demo_\""));
    }

    #[test]
    fn unique_prefixes_differ() {
        let a = Prefix::unique_for_test();
        let b = Prefix::unique_for_test();
        assert_ne!(a, b);
        assert!(a
            .as_str()
            .starts_with(&format!("sge_t_{}_", std::process::id())));
    }
}
