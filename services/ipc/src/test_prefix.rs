//! [`TestPrefix`]: a fresh prefix per test, its files removed on drop.
//!
//! ```
//! let t = sge_ipc::TestPrefix::new();
//! assert!(t.prefix().as_str().starts_with("sge_t_"));
//! let node = sge_ipc::node("sge-test-prefix-doc", t.config()).unwrap();
//! drop(node);
//! let prefix = t.prefix().as_str().to_string();
//! drop(t);
//! assert!(sge_ipc::prefix_files(&prefix).is_empty());
//! ```

use iceoryx2::prelude::*;

use crate::cleanup::remove_prefix_files;
use crate::prefix::Prefix;

/// A unique prefix for one test ([`Prefix::unique_for_test`]) whose files are
/// removed from `/dev/shm` (and the iceoryx2 root directory) on drop.
/// Create it before any node of the test so that it is dropped after them.
#[derive(Debug)]
pub struct TestPrefix {
    prefix: Prefix,
    config: Config,
}

impl TestPrefix {
    /// A fresh prefix and its config.
    pub fn new() -> Self {
        let prefix = Prefix::unique_for_test();
        let config = prefix.config();
        Self { prefix, config }
    }

    /// The prefix.
    pub fn prefix(&self) -> &Prefix {
        &self.prefix
    }

    /// The config with this prefix.
    pub fn config(&self) -> &Config {
        &self.config
    }
}

impl Default for TestPrefix {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for TestPrefix {
    fn drop(&mut self) {
        let _ = remove_prefix_files(self.prefix.as_str());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prefix::{node, NodeCreateError};

    #[test]
    fn node_names_are_validated() {
        let t = TestPrefix::new();
        assert!(matches!(
            node(&"x".repeat(300), t.config()),
            Err(NodeCreateError::InvalidName { .. })
        ));
        let n = node("sge-ipc-test", t.config()).unwrap();
        assert_eq!(n.name().as_str(), "sge-ipc-test");
    }
}
