//! [`now_ns`]: `CLOCK_MONOTONIC` in nanoseconds, the one clock of every
//! sample header.
//!
//! Read with `libc::clock_gettime(CLOCK_MONOTONIC)`, not with an anchored
//! `std::time::Instant`: the value must mean the same in every process of the
//! machine (and in C or Python clients, which read the same clock), so that
//! `published_at_ns - born_at_ns` across processes is a latency. An
//! `Instant` anchor would be private to one process.
//!
//! # Examples
//!
//! ```
//! let a = sge_ipc::now_ns();
//! let b = sge_ipc::now_ns();
//! assert!(b >= a && a > 0);
//! ```

/// `CLOCK_MONOTONIC` now, in nanoseconds (since an unspecified start, usually
/// boot). Monotonic and shared by all processes of one machine.
#[allow(unsafe_code)] // clock_gettime(2)
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always
    // supported on Linux, so the call cannot fail (it would leave 0 if it did).
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_in_nanoseconds() {
        let a = now_ns();
        std::thread::sleep(std::time::Duration::from_millis(5));
        let b = now_ns();
        assert!(b - a >= 5_000_000, "{a} {b}");
        assert!(b - a < 5_000_000_000, "{a} {b}");
    }
}
