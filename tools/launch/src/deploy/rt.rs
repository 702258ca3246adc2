//! Real-time settings of one process of the graph: CPU affinity, a
//! `SCHED_FIFO` priority, and `mlockall` (docs/deploy.md, "Real-time
//! settings").
//!
//! The graph declares them per process (`cpu_affinity = [1]`,
//! `sched_fifo_priority = 50`, `mlockall = true`). `sge run` checks before
//! the start that it may grant them ([`preflight`]: it refuses to start
//! with the missing capability named, never a silent no-op), then
//! - the supervisor sets the affinity and the scheduling class in the
//!   forked child before `exec` ([`ChildRt::apply`]), so every thread the
//!   process starts inherits them;
//! - `mlockall` must be called by the process itself: the supervisor sets
//!   `SGE_MLOCKALL=1` and the services' `sge_ipc::init_tracing` honours it
//!   (a process that cannot lock its memory exits with the reason).
//!
//! The settings travel from the graph to the supervisor in the process's
//! environment ([`Realtime::env`], [`ChildRt::from_env`]): the child sees
//! the same values the supervisor applied.
//!
//! ```
//! use sge_launch::deploy::rt::{ChildRt, Realtime};
//! let rt = Realtime { cpu_affinity: Some(vec![0]), sched_fifo_priority: Some(10), mlockall: true };
//! let env = rt.env();
//! assert!(env.contains(&("SGE_RT_CPU_AFFINITY".into(), "0".into())));
//! assert!(env.contains(&("SGE_MLOCKALL".into(), "1".into())));
//! assert_eq!(ChildRt::from_env(&env).unwrap().settings(), rt);
//! ```

use serde::Serialize;

/// Environment variable: the CPUs of the affinity mask, comma-separated.
pub const ENV_CPU_AFFINITY: &str = "SGE_RT_CPU_AFFINITY";
/// Environment variable: the `SCHED_FIFO` priority (1–99).
pub const ENV_SCHED_FIFO: &str = "SGE_RT_SCHED_FIFO";
/// Environment variable honoured by the services' startup: `1` = call
/// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
pub const ENV_MLOCKALL: &str = "SGE_MLOCKALL";

/// The highest CPU number an affinity mask may name (`CPU_SETSIZE` − 1).
pub const MAX_CPU: usize = 1023;

/// A process's real-time settings as the graph declares them. All off by
/// default.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Realtime {
    /// Run only on these CPUs.
    pub cpu_affinity: Option<Vec<usize>>,
    /// Run under `SCHED_FIFO` at this priority (1 = lowest, 99 = highest).
    pub sched_fifo_priority: Option<i32>,
    /// Lock all current and future memory (no page faults on the hot path).
    pub mlockall: bool,
}

/// A bad real-time setting in the graph or the environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtConfigError {
    /// An empty CPU list, or a CPU above [`MAX_CPU`].
    #[error("cpu_affinity must list CPUs 0..={MAX_CPU}, got {0:?}")]
    Affinity(String),
    /// A priority outside 1..=99.
    #[error("sched_fifo_priority must be 1..=99, got {0}")]
    Priority(String),
}

impl Realtime {
    /// Whether any setting is on.
    pub fn is_set(&self) -> bool {
        self.cpu_affinity.is_some() || self.sched_fifo_priority.is_some() || self.mlockall
    }

    /// Checks the values' ranges.
    ///
    /// # Errors
    /// [`RtConfigError`].
    pub fn validate(&self) -> Result<(), RtConfigError> {
        if let Some(cpus) = &self.cpu_affinity {
            if cpus.is_empty() || cpus.iter().any(|&c| c > MAX_CPU) {
                return Err(RtConfigError::Affinity(format!("{cpus:?}")));
            }
        }
        if let Some(p) = self.sched_fifo_priority {
            if !(1..=99).contains(&p) {
                return Err(RtConfigError::Priority(p.to_string()));
            }
        }
        Ok(())
    }

    /// The environment variables that carry these settings to the
    /// supervisor and the process.
    pub fn env(&self) -> Vec<(String, String)> {
        let mut env = Vec::new();
        if let Some(cpus) = &self.cpu_affinity {
            let list: Vec<String> = cpus.iter().map(usize::to_string).collect();
            env.push((ENV_CPU_AFFINITY.to_string(), list.join(",")));
        }
        if let Some(p) = self.sched_fifo_priority {
            env.push((ENV_SCHED_FIFO.to_string(), p.to_string()));
        }
        if self.mlockall {
            env.push((ENV_MLOCKALL.to_string(), "1".to_string()));
        }
        env
    }
}

/// The settings the supervisor applies in a forked child, prepared before
/// the fork (no allocation in the child).
#[derive(Clone, Copy)]
pub struct ChildRt {
    affinity: Option<libc::cpu_set_t>,
    priority: Option<i32>,
    mlockall: bool,
    cpus: [u16; 8],
    ncpus: usize,
}

impl std::fmt::Debug for ChildRt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChildRt")
            .field("cpus", &&self.cpus[..self.ncpus])
            .field("priority", &self.priority)
            .field("mlockall", &self.mlockall)
            .finish()
    }
}

impl ChildRt {
    /// Reads the settings from a process's extra environment (what
    /// [`Realtime::env`] wrote); none set = nothing to apply.
    ///
    /// # Errors
    /// [`RtConfigError`] for a malformed value.
    pub fn from_env(env: &[(String, String)]) -> Result<Self, RtConfigError> {
        let get = |k: &str| env.iter().rev().find(|(n, _)| n == k).map(|(_, v)| v);
        let mut rt = Realtime::default();
        if let Some(v) = get(ENV_CPU_AFFINITY) {
            let cpus: Result<Vec<usize>, _> = v.split(',').map(|c| c.trim().parse()).collect();
            rt.cpu_affinity = Some(cpus.map_err(|_| RtConfigError::Affinity(v.clone()))?);
        }
        if let Some(v) = get(ENV_SCHED_FIFO) {
            rt.sched_fifo_priority = Some(
                v.trim()
                    .parse()
                    .map_err(|_| RtConfigError::Priority(v.clone()))?,
            );
        }
        rt.mlockall = get(ENV_MLOCKALL).is_some_and(|v| v == "1");
        rt.validate()?;
        Ok(Self::new(&rt))
    }

    /// Prepares `rt` (already validated: CPUs above [`MAX_CPU`] are left out).
    pub fn new(rt: &Realtime) -> Self {
        let mut cpus = [0u16; 8];
        let mut ncpus = 0;
        let affinity = rt.cpu_affinity.as_ref().map(|list| {
            let mut set = empty_cpu_set();
            for &c in list.iter().filter(|&&c| c <= MAX_CPU) {
                if ncpus < cpus.len() {
                    cpus[ncpus] = c as u16;
                    ncpus += 1;
                }
                cpu_set_add(&mut set, c);
            }
            set
        });
        Self {
            affinity,
            priority: rt.sched_fifo_priority,
            mlockall: rt.mlockall,
            cpus,
            ncpus,
        }
    }

    /// The settings, back as a [`Realtime`] (the CPU list as far as the
    /// first 8, for reports).
    pub fn settings(&self) -> Realtime {
        Realtime {
            cpu_affinity: self.affinity.map(|_| {
                self.cpus[..self.ncpus]
                    .iter()
                    .map(|&c| c as usize)
                    .collect()
            }),
            sched_fifo_priority: self.priority,
            mlockall: self.mlockall,
        }
    }

    /// Whether there is anything for the supervisor to do.
    pub fn is_set(&self) -> bool {
        self.affinity.is_some() || self.priority.is_some()
    }

    /// Sets the affinity and the scheduling class of the calling process.
    /// Only system calls: safe in a forked child before `exec`.
    ///
    /// # Errors
    /// The OS error of `sched_setaffinity` or `sched_setscheduler`.
    #[allow(unsafe_code)] // sched_setaffinity(2), sched_setscheduler(2)
    pub fn apply(&self) -> std::io::Result<()> {
        if let Some(set) = &self.affinity {
            // SAFETY: `set` is a valid cpu_set_t of the size passed.
            let r =
                unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) };
            if r != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        if let Some(p) = self.priority {
            let param = libc::sched_param { sched_priority: p };
            // SAFETY: a valid sched_param for the calling process.
            if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(())
    }
}

#[allow(unsafe_code)] // mem::zeroed of a plain-bits C struct
fn empty_cpu_set() -> libc::cpu_set_t {
    // SAFETY: cpu_set_t is an array of integers; all-zero is the empty set.
    unsafe { std::mem::zeroed() }
}

#[allow(unsafe_code)] // CPU_SET
fn cpu_set_add(set: &mut libc::cpu_set_t, cpu: usize) {
    // SAFETY: cpu <= MAX_CPU < CPU_SETSIZE (checked by the callers).
    unsafe { libc::CPU_SET(cpu, set) }
}

/// What a process of the graph asks for that this machine will not grant,
/// with the fix.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RtProblem {
    /// The setting (`cpu_affinity`, `sched_fifo_priority`, `mlockall`).
    pub setting: &'static str,
    /// What is missing.
    pub cause: String,
    /// How to grant it.
    pub fix: String,
}

/// The CPUs this process may run on (`sched_getaffinity`).
///
/// # Errors
/// The OS error.
#[allow(unsafe_code)] // sched_getaffinity(2), CPU_ISSET
pub fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    let mut set = empty_cpu_set();
    // SAFETY: a valid set of the size passed.
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } != 0
    {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: reads of a valid set, cpu < CPU_SETSIZE.
    Ok((0..=MAX_CPU)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect())
}

/// Whether the effective capability set holds capability number `cap`
/// (from /proc/self/status).
pub fn has_capability(cap: u32) -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("CapEff:"))
                .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
        })
        .is_some_and(|bits| bits & (1u64 << cap) != 0)
}

/// `CAP_IPC_LOCK`'s number.
pub const CAP_IPC_LOCK: u32 = 14;
/// `CAP_SYS_NICE`'s number.
pub const CAP_SYS_NICE: u32 = 23;

/// The soft limit of `resource`; `None` = unlimited.
#[allow(unsafe_code)] // getrlimit(2)
pub fn soft_limit(resource: libc::__rlimit_resource_t) -> std::io::Result<Option<u64>> {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: a valid rlimit out-pointer.
    if unsafe { libc::getrlimit(resource, &mut r) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok((r.rlim_cur != libc::RLIM_INFINITY).then_some(r.rlim_cur))
}

/// Tries `SCHED_FIFO` at `priority` on a short-lived thread of this
/// process (the real call, so a container's missing real-time budget
/// shows too); the thread ends right after.
///
/// # Errors
/// The OS error of `sched_setscheduler`.
#[allow(unsafe_code)] // gettid, sched_setscheduler(2)
pub fn try_sched_fifo(priority: i32) -> std::io::Result<()> {
    std::thread::spawn(move || {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: gettid has no preconditions; a valid sched_param for
        // this thread only.
        let r = unsafe {
            let tid = libc::gettid();
            libc::sched_setscheduler(tid, libc::SCHED_FIFO, &param)
        };
        if r == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    })
    .join()
    .unwrap_or_else(|_| Err(std::io::Error::other("probe thread panicked")))
}

/// What of `rt` this machine (as this user) will not grant. Empty = all
/// fine.
pub fn preflight(rt: &Realtime) -> Vec<RtProblem> {
    let mut problems = Vec::new();
    if let Some(cpus) = &rt.cpu_affinity {
        match allowed_cpus() {
            Ok(allowed) => {
                let missing: Vec<usize> = cpus
                    .iter()
                    .copied()
                    .filter(|c| !allowed.contains(c))
                    .collect();
                if !missing.is_empty() {
                    problems.push(RtProblem {
                        setting: "cpu_affinity",
                        cause: format!("CPUs {missing:?} are not available (this process may use {allowed:?})"),
                        fix: "list CPUs that exist and are in the cgroup/cpuset of the service (nproc; taskset -p $$)".into(),
                    });
                }
            }
            Err(e) => problems.push(RtProblem {
                setting: "cpu_affinity",
                cause: format!("sched_getaffinity failed: {e}"),
                fix: "remove cpu_affinity from the graph".into(),
            }),
        }
    }
    if let Some(p) = rt.sched_fifo_priority {
        if let Err(e) = try_sched_fifo(p) {
            let limit = match soft_limit(libc::RLIMIT_RTPRIO) {
                Ok(Some(l)) => l.to_string(),
                Ok(None) => "unlimited".into(),
                Err(_) => "unknown".into(),
            };
            problems.push(RtProblem {
                setting: "sched_fifo_priority",
                cause: format!(
                    "SCHED_FIFO priority {p} refused ({e}); CAP_SYS_NICE {}, ulimit -r {limit}",
                    if has_capability(CAP_SYS_NICE) {
                        "held"
                    } else {
                        "missing"
                    }
                ),
                fix: format!(
                    "grant CAP_SYS_NICE (systemd: AmbientCapabilities=CAP_SYS_NICE) or an rtprio \
                     limit >= {p} (LimitRTPRIO={p}; /etc/security/limits.d: `USER - rtprio {p}`); \
                     in a container also a real-time budget (cpu.rt_runtime_us / --cpu-rt-runtime)"
                ),
            });
        }
    }
    if rt.mlockall && !has_capability(CAP_IPC_LOCK) {
        match soft_limit(libc::RLIMIT_MEMLOCK) {
            Ok(None) => {}
            limit => problems.push(RtProblem {
                setting: "mlockall",
                cause: format!(
                    "no CAP_IPC_LOCK and ulimit -l is {} KiB: the process could lock only that much",
                    limit.ok().flatten().map_or("unknown".into(), |l| (l / 1024).to_string())
                ),
                fix: "grant CAP_IPC_LOCK (systemd: AmbientCapabilities=CAP_IPC_LOCK) or \
                      LimitMEMLOCK=infinity (/etc/security/limits.d: `USER - memlock unlimited`)"
                    .into(),
            }),
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip_through_the_environment() {
        let rt = Realtime {
            cpu_affinity: Some(vec![0, 3]),
            sched_fifo_priority: Some(80),
            mlockall: false,
        };
        let env = rt.env();
        assert_eq!(
            env,
            [
                (ENV_CPU_AFFINITY.to_string(), "0,3".to_string()),
                (ENV_SCHED_FIFO.to_string(), "80".to_string())
            ]
        );
        let child = ChildRt::from_env(&env).unwrap();
        assert!(child.is_set());
        assert_eq!(child.settings(), rt);
        let none = ChildRt::from_env(&[]).unwrap();
        assert!(!none.is_set() && !none.settings().is_set());
    }

    #[test]
    fn bad_values_are_rejected() {
        let e =
            |k: &str, v: &str| ChildRt::from_env(&[(k.to_string(), v.to_string())]).unwrap_err();
        assert!(matches!(
            e(ENV_CPU_AFFINITY, "0,x"),
            RtConfigError::Affinity(_)
        ));
        assert!(matches!(
            e(ENV_CPU_AFFINITY, "5000"),
            RtConfigError::Affinity(_)
        ));
        assert!(matches!(e(ENV_SCHED_FIFO, "0"), RtConfigError::Priority(_)));
        assert!(matches!(
            e(ENV_SCHED_FIFO, "100"),
            RtConfigError::Priority(_)
        ));
        assert!(Realtime {
            cpu_affinity: Some(vec![]),
            ..Realtime::default()
        }
        .validate()
        .is_err());
    }

    #[test]
    fn a_cpu_outside_the_allowed_set_is_a_problem_with_its_fix() {
        let allowed = allowed_cpus().unwrap();
        assert!(!allowed.is_empty());
        let rt = Realtime {
            cpu_affinity: Some(vec![MAX_CPU]),
            ..Realtime::default()
        };
        let p = preflight(&rt);
        assert_eq!(p.len(), 1, "{p:?}");
        assert_eq!(p[0].setting, "cpu_affinity");
        assert!(p[0].cause.contains("1023"), "{p:?}");
        // An allowed CPU is fine.
        let ok = Realtime {
            cpu_affinity: Some(vec![allowed[0]]),
            ..Realtime::default()
        };
        assert!(preflight(&ok).is_empty());
    }

    #[test]
    fn the_fifo_probe_agrees_with_the_preflight() {
        // Whatever this machine grants, the two must say the same.
        let probe = try_sched_fifo(1);
        let p = preflight(&Realtime {
            sched_fifo_priority: Some(1),
            ..Realtime::default()
        });
        assert_eq!(probe.is_ok(), p.is_empty(), "{probe:?} {p:?}");
        if let Some(problem) = p.first() {
            assert!(problem.fix.contains("CAP_SYS_NICE"));
        }
    }

    #[test]
    fn the_child_settings_apply_to_a_real_child() {
        // Affinity to one allowed CPU, applied in a forked child, shows in
        // its /proc status.
        let cpu = allowed_cpus().unwrap()[0];
        let rt = ChildRt::new(&Realtime {
            cpu_affinity: Some(vec![cpu]),
            ..Realtime::default()
        });
        let mut cmd = std::process::Command::new("/bin/sh");
        cmd.args(["-c", "grep Cpus_allowed_list /proc/self/status"]);
        #[allow(unsafe_code)]
        // SAFETY: apply() makes only system calls.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut cmd, move || rt.apply());
        }
        let out = cmd.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            text.split_whitespace().last(),
            Some(cpu.to_string().as_str()),
            "{text}"
        );
    }
}
