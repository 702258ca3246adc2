//! The run identity: every process that `sge run` starts gets the run's
//! `SGE_RUN_ID` (a random non-zero `u32`), and every sample it publishes
//! carries it in [`SampleHeader::run_id`](sge_types::SampleHeader::run_id).
//! The supervisor and the core count only their own run's samples; a mock,
//! a foreign client or another run's process (run id 0 or another) is
//! counted apart, so a flood on a topic never passes for the graph's work.
//!
//! # Examples
//!
//! ```
//! let id = sge_ipc::new_run_id();
//! assert_ne!(id, 0);
//! assert_eq!(sge_ipc::run_id_from(Some(&id.to_string())), id);
//! assert_eq!(sge_ipc::run_id_from(Some("not a number")), 0);
//! assert_eq!(sge_ipc::run_id_from(None), 0);
//! ```

/// The environment variable `sge run` sets for each of its processes.
pub const RUN_ID_ENV: &str = "SGE_RUN_ID";

/// This process's run identity: [`RUN_ID_ENV`] as a `u32`, or 0 (a process
/// started on its own).
pub fn run_id() -> u32 {
    run_id_from(std::env::var(RUN_ID_ENV).ok().as_deref())
}

/// The run identity of an environment value: a decimal `u32`, else 0.
pub fn run_id_from(value: Option<&str>) -> u32 {
    value.and_then(|v| v.trim().parse().ok()).unwrap_or(0)
}

/// A fresh run identity: random and non-zero (from `/dev/urandom`, else the
/// clock and the pid).
pub fn new_run_id() -> u32 {
    use std::io::Read;
    let mut b = [0u8; 4];
    let random = std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut b))
        .is_ok();
    let id = if random {
        u32::from_le_bytes(b)
    } else {
        let t = crate::now_ns();
        (t ^ (t >> 32) ^ u64::from(std::process::id())) as u32
    };
    id.max(1)
}
