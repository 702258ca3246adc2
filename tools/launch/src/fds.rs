//! File descriptors of a child process: none but stdio survives `exec`.

/// Marks every file descriptor above stdin/stdout/stderr close-on-exec
/// (`close_range(3, ~0, CLOSE_RANGE_CLOEXEC)`, else `fcntl` on 3..4096), so
/// an exec'd child inherits nothing but its stdio. Only async-signal-safe
/// calls: usable in `pre_exec`.
#[allow(unsafe_code)] // close_range(2), fcntl(2)
pub(crate) fn cloexec_above_stdio() {
    // SAFETY: plain syscalls on descriptor numbers; no memory is passed.
    unsafe {
        if libc::close_range(
            3,
            libc::c_uint::MAX,
            libc::CLOSE_RANGE_CLOEXEC as libc::c_int,
        ) != 0
        {
            for fd in 3..4096 {
                libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC);
            }
        }
    }
}
