//! Looking at processes from the outside (Linux `/proc`): is a pid a live
//! process, which processes did a pid start, waiting for a condition.
//!
//! A process that exited but was not reaped is a zombie: `kill(pid, 0)`
//! still succeeds for it, so "alive" here means "exists and is not a
//! zombie".
//!
//! # Examples
//!
//! ```
//! use sge_tests::procs;
//! let me = std::process::id();
//! assert!(procs::is_live(me));
//! assert_eq!(procs::comm(me).as_deref().map(|c| !c.is_empty()), Some(true));
//! ```

use std::time::{Duration, Instant};

/// `(state, ppid, pgrp, comm)` from `/proc/<pid>/stat`.
fn stat(pid: u32) -> Option<(String, u32, u32, String)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let open = text.find('(')?;
    let (head, rest) = text.rsplit_once(')')?;
    let comm = head.get(open + 1..)?.to_string();
    let mut f = rest.split_whitespace();
    let state = f.next()?.to_string();
    let ppid = f.next()?.parse().ok()?;
    let pgrp = f.next()?.parse().ok()?;
    Some((state, ppid, pgrp, comm))
}

/// `true` if `pid` exists and is not a zombie.
pub fn is_live(pid: u32) -> bool {
    stat(pid).is_some_and(|(s, ..)| s != "Z" && s != "X")
}

/// The command name (`comm`, at most 15 bytes) of `pid`.
pub fn comm(pid: u32) -> Option<String> {
    stat(pid).map(|(.., c)| c)
}

fn all_pids() -> Vec<u32> {
    std::fs::read_dir("/proc")
        .map(|d| {
            d.flatten()
                .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse().ok()))
                .collect()
        })
        .unwrap_or_default()
}

/// The live children of `ppid`, with their command names.
pub fn children(ppid: u32) -> Vec<(u32, String)> {
    all_pids()
        .into_iter()
        .filter_map(|p| {
            let (state, pp, _, comm) = stat(p)?;
            (pp == ppid && state != "Z" && state != "X").then_some((p, comm))
        })
        .collect()
}

/// The live members of process group `pgid`.
pub fn group_members(pgid: u32) -> Vec<u32> {
    all_pids()
        .into_iter()
        .filter(|&p| stat(p).is_some_and(|(s, _, g, _)| g == pgid && s != "Z" && s != "X"))
        .collect()
}

/// Polls `cond` every 20 ms until it holds (`true`) or `timeout` passes
/// (`false`).
pub fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + timeout;
    loop {
        if cond() {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `sig` to `pid`; `false` if it does not exist.
#[allow(unsafe_code)]
pub fn signal(pid: u32, sig: i32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid, sig) == 0 }
}

/// Sends `sig` to process group `pgid`; `false` if the group is empty.
#[allow(unsafe_code)]
pub fn signal_group(pgid: u32, sig: i32) -> bool {
    let Ok(pgid) = i32::try_from(pgid) else {
        return false;
    };
    // SAFETY: kill has no memory-safety preconditions; -pgid names a group.
    unsafe { libc::kill(-pgid, sig) == 0 }
}
