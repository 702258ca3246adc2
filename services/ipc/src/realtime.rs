//! `mlockall` on request of the process graph: `sge run` sets
//! `SGE_MLOCKALL=1` for a process whose graph entry says `mlockall = true`
//! (docs/deploy.md, "Real-time settings"), and [`crate::init_tracing`] —
//! the first call of every service's `main` — honours it through
//! [`apply_mlockall_from_env`]. Affinity and `SCHED_FIFO` need no help from
//! the process: the supervisor sets them before `exec`.

/// The environment variable (the same name as sge-tools' `deploy::rt`).
pub const ENV_MLOCKALL: &str = "SGE_MLOCKALL";

/// `mlockall` was asked for and refused.
#[derive(Debug, thiserror::Error)]
#[error(
    "{ENV_MLOCKALL}=1: mlockall(MCL_CURRENT | MCL_FUTURE) failed: {0}; grant CAP_IPC_LOCK \
     (systemd: AmbientCapabilities=CAP_IPC_LOCK) or raise the memlock limit \
     (LimitMEMLOCK=infinity, ulimit -l unlimited), or remove `mlockall` from the graph"
)]
pub struct MlockError(pub std::io::Error);

/// Locks all current and future memory if `SGE_MLOCKALL` is `1`.
/// Returns whether it locked; any other value than `1` or `0` is an error
/// too (a typo must not turn the setting off silently).
///
/// # Errors
/// [`MlockError`] if asked for and refused, or the value is not `0`/`1`.
#[allow(unsafe_code)] // mlockall(2)
pub fn apply_mlockall_from_env() -> Result<bool, MlockError> {
    match std::env::var(ENV_MLOCKALL).as_deref() {
        Err(_) | Ok("0") | Ok("") => Ok(false),
        Ok("1") => {
            // SAFETY: mlockall has no memory-safety preconditions.
            if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
                Ok(true)
            } else {
                Err(MlockError(std::io::Error::last_os_error()))
            }
        }
        Ok(other) => Err(MlockError(std::io::Error::other(format!(
            "the value must be 0 or 1, got {other:?}"
        )))),
    }
}
