//! The process graph file of `sge run`: which processes to start, with which
//! arguments, and how to restart them.
//!
//! A graph is TOML: an optional `[defaults]` table and one `[[process]]` table
//! per process. Arguments may contain the substitutions `{prefix}`,
//! `{vicon_port}`, `{checkpoint}`, `{condition}` and `{run_dir}`; `{{` and
//! `}}` stand for literal braces. An unknown name is an error when the graph
//! is loaded, not when the process starts.
//!
//! ```toml
//! [defaults]
//! restart = "on-failure"     # always | on-failure | never
//! max_restarts = 10          # per process and run
//! backoff_base_ms = 200      # first restart delay; doubles per consecutive crash
//! backoff_max_ms = 5000      # the doubling stops here
//! stable_after_ms = 10000    # running this long resets the doubling
//!
//! [[process]]
//! name = "core"
//! binary = "sge-core"        # next to `sge`; a path if it contains a '/'
//! args = ["--prefix", "{prefix}", "--checkpoint", "{checkpoint}"]
//! restart = "always"         # overrides the default; so may the other fields
//! sched_fifo_priority = 50   # optional real-time settings, with cpu_affinity = [1]
//!                            # and mlockall = true (crate::deploy::rt, docs/deploy.md)
//!
//! [[process]]
//! name = "teacher"
//! binary = "sge-teacher"
//! args = ["--prefix", "{prefix}"]
//! only_in = "guide"          # started only with --condition guide
//! publishes = [{ topic = "sge/speech/text", type = "sge::TextLine" }]
//! subscribes = [
//!     { topic = "sge/belief/state", type = "sge::BeliefState" },
//!     # optional: no publisher in the graph is fine (a tool may publish)
//!     { topic = "sge/face/cue", type = "sge::FaceCue", optional = true },
//! ]
//! ```
//!
//! `publishes` and `subscribes` declare the process's connections: topic
//! and payload type as the `sge-types` registry names them (`[u8]` for
//! camera frames). [`crate::check`] validates them (every subscription has a
//! publisher, no unknown topic, types match the registry) and draws the
//! graph for Graphviz.
//!
//! # Examples
//!
//! ```
//! use sge_launch::graph::{Condition, Graph, RestartPolicy, Vars};
//!
//! let graph = Graph::parse(r#"
//!     [[process]]
//!     name = "core"
//!     binary = "sge-core"
//!     args = ["--prefix", "{prefix}", "--checkpoint", "{checkpoint}"]
//!     restart = "always"
//!
//!     [[process]]
//!     name = "teacher"
//!     binary = "sge-teacher"
//!     args = ["--prefix", "{prefix}"]
//!     only_in = "guide"
//! "#).unwrap();
//!
//! // SELF leaves the teacher out.
//! let selected: Vec<_> = graph.processes_for(Condition::SelfLearning).collect();
//! assert_eq!(selected.len(), 1);
//! assert_eq!(selected[0].restart, RestartPolicy::Always);
//!
//! let vars = Vars {
//!     prefix: "sge_".into(),
//!     vicon_port: 51001,
//!     checkpoint: "/tmp/cp.bin".into(),
//!     condition: Condition::SelfLearning,
//!     run_dir: "/tmp".into(),
//! };
//! assert_eq!(
//!     selected[0].expand_args(&vars).unwrap(),
//!     ["--prefix", "sge_", "--checkpoint", "/tmp/cp.bin"]
//! );
//! ```

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// The graph shipped with `sge`: every process of the simulated robot.
pub const DEFAULT_GRAPH: &str = include_str!("../graph/default.toml");

/// The experimental condition of a run (SGE-SPEC R10.5): the robot alone, or
/// with a teacher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
pub enum Condition {
    /// SELF: the robot learns alone.
    #[serde(rename = "self")]
    #[value(name = "self")]
    SelfLearning,
    /// GUIDE: a (simulated) teacher is in the room.
    #[serde(rename = "guide")]
    #[value(name = "guide")]
    Guide,
}

impl Condition {
    /// The name used on the command line and in graph files.
    pub const fn name(self) -> &'static str {
        match self {
            Condition::SelfLearning => "self",
            Condition::Guide => "guide",
        }
    }
}

/// When a process that exited is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// After any exit, a clean one included.
    Always,
    /// After a non-zero exit status or death by a signal.
    OnFailure,
    /// Never: an exited process stays down.
    Never,
}

impl RestartPolicy {
    /// Whether an exit with this outcome calls for a restart.
    pub const fn restarts_after(self, success: bool) -> bool {
        match self {
            RestartPolicy::Always => true,
            RestartPolicy::OnFailure => !success,
            RestartPolicy::Never => false,
        }
    }
}

/// Exponential backoff between restarts of one process.
///
/// The n-th consecutive restart (n ≥ 1) waits `min(base · 2^(n−1), max)`.
/// A process that ran at least `stable_after` before it exited starts the
/// count again at n = 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Backoff {
    /// The delay before the first restart.
    pub base: Duration,
    /// The longest delay.
    pub max: Duration,
    /// A run at least this long resets the doubling.
    pub stable_after: Duration,
}

impl Backoff {
    /// The delay before consecutive restart number `n` (1 = the first;
    /// 0 is treated as 1).
    ///
    /// ```
    /// use std::time::Duration;
    /// use sge_launch::graph::Backoff;
    /// let b = Backoff {
    ///     base: Duration::from_millis(100),
    ///     max: Duration::from_millis(1000),
    ///     stable_after: Duration::from_secs(10),
    /// };
    /// let ms: Vec<u128> = (1..=6).map(|n| b.delay(n).as_millis()).collect();
    /// assert_eq!(ms, [100, 200, 400, 800, 1000, 1000]);
    /// ```
    pub fn delay(&self, n: u32) -> Duration {
        let shift = n.saturating_sub(1).min(31);
        let factor = 1u32 << shift;
        self.base.saturating_mul(factor).min(self.max)
    }
}

/// Values for the `[defaults]` table; each process may override each field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Defaults {
    /// The restart policy.
    pub restart: RestartPolicy,
    /// Restarts allowed per process and run; after that the process stays
    /// down and the run reports it.
    pub max_restarts: u32,
    /// The first restart delay, ms.
    pub backoff_base_ms: u64,
    /// The longest restart delay, ms.
    pub backoff_max_ms: u64,
    /// A run of at least this many ms resets the backoff doubling.
    pub stable_after_ms: u64,
}

impl Default for Defaults {
    fn default() -> Self {
        Self {
            restart: RestartPolicy::OnFailure,
            max_restarts: 10,
            backoff_base_ms: 200,
            backoff_max_ms: 5_000,
            stable_after_ms: 10_000,
        }
    }
}

/// One `[[process]]` table as written in the file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProcess {
    name: String,
    binary: String,
    #[serde(default)]
    package: Option<String>,
    #[serde(default)]
    args: Vec<String>,
    #[serde(default)]
    env: BTreeMap<String, String>,
    #[serde(default)]
    restart: Option<RestartPolicy>,
    #[serde(default)]
    max_restarts: Option<u32>,
    #[serde(default)]
    backoff_base_ms: Option<u64>,
    #[serde(default)]
    backoff_max_ms: Option<u64>,
    #[serde(default)]
    stable_after_ms: Option<u64>,
    #[serde(default)]
    only_in: Option<Condition>,
    #[serde(default)]
    publishes: Vec<RawPort>,
    #[serde(default)]
    subscribes: Vec<RawSubscription>,
    // Real-time settings (crate::deploy::rt).
    #[serde(default)]
    cpu_affinity: Option<Vec<usize>>,
    #[serde(default)]
    sched_fifo_priority: Option<i32>,
    #[serde(default)]
    mlockall: bool,
}

/// One entry of `publishes` as written in the file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPort {
    topic: String,
    #[serde(rename = "type")]
    type_name: String,
}

/// One entry of `subscribes` as written in the file.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSubscription {
    topic: String,
    #[serde(rename = "type")]
    type_name: String,
    #[serde(default)]
    optional: bool,
}

/// A topic a process publishes or subscribes to, as the graph declares it.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize)]
pub struct Port {
    /// The iceoryx2 service name (`sge/mocap/frame`).
    pub topic: String,
    /// The payload type as the `sge-types` registry names it
    /// (`sge::MocapFrame`; a slice of bytes is `[u8]`).
    pub type_name: String,
    /// For a subscription: it may have no publisher in the graph (a tool
    /// outside the graph, such as `sge speech say`, may publish). Always
    /// `false` for a publication.
    pub optional: bool,
}

#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGraph {
    #[serde(default)]
    defaults: Defaults,
    #[serde(default)]
    process: Vec<RawProcess>,
}

/// One process of the graph, defaults applied.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ProcessSpec {
    /// A short unique name ("core"), used in logs, progress and the summary.
    pub name: String,
    /// The executable: a file name looked up next to the `sge` executable,
    /// or a path (relative to the current directory) if it contains a `/`.
    pub binary: String,
    /// The Cargo package that builds `binary` (default: `binary`), for the
    /// automatic build of missing binaries.
    pub package: String,
    /// Arguments, substitutions not yet applied.
    pub args: Vec<String>,
    /// Extra environment variables (values are substituted too).
    pub env: BTreeMap<String, String>,
    /// The restart policy.
    pub restart: RestartPolicy,
    /// Restarts allowed in one run.
    pub max_restarts: u32,
    /// Delays between restarts.
    pub backoff: Backoff,
    /// Started only in this condition; `None` = always.
    pub only_in: Option<Condition>,
    /// The topics it publishes.
    pub publishes: Vec<Port>,
    /// The topics it subscribes to.
    pub subscribes: Vec<Port>,
    /// CPU affinity, `SCHED_FIFO`, `mlockall` (`cpu_affinity`,
    /// `sched_fifo_priority`, `mlockall` in the file; docs/deploy.md).
    pub realtime: crate::deploy::rt::Realtime,
}

/// The values substituted into arguments and environment values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Vars {
    /// `{prefix}`: the iceoryx2 prefix of the run.
    pub prefix: String,
    /// `{vicon_port}`: the UDP port of the Vicon object stream.
    pub vicon_port: u16,
    /// `{checkpoint}`: the core's checkpoint file.
    pub checkpoint: String,
    /// `{condition}`: `self` or `guide`.
    pub condition: Condition,
    /// `{run_dir}`: the run's folder (logs, default checkpoint).
    pub run_dir: String,
}

/// The names `{…}` may hold.
pub const VARIABLES: &[&str] = &["prefix", "vicon_port", "checkpoint", "condition", "run_dir"];

impl Vars {
    fn get(&self, name: &str) -> Option<String> {
        match name {
            "prefix" => Some(self.prefix.clone()),
            "vicon_port" => Some(self.vicon_port.to_string()),
            "checkpoint" => Some(self.checkpoint.clone()),
            "condition" => Some(self.condition.name().to_string()),
            "run_dir" => Some(self.run_dir.clone()),
            _ => None,
        }
    }
}

/// Why a template string could not be expanded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SubstituteError {
    /// `{name}` with a name that is not in [`VARIABLES`].
    #[error("unknown substitution {{{0}}} (known: {known})", known = VARIABLES.join(", "))]
    UnknownVariable(String),
    /// A `{` without its `}`, or a lone `}`.
    #[error("unbalanced brace in {0:?} (write {{{{ or }}}} for a literal brace)")]
    Unbalanced(String),
}

/// Expands `{name}` in `template` with `lookup`; `{{` and `}}` are literal
/// braces.
fn expand(
    template: &str,
    lookup: impl Fn(&str) -> Option<String>,
) -> Result<String, SubstituteError> {
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(i) = rest.find(['{', '}']) {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        if let Some(after) = tail.strip_prefix("{{") {
            out.push('{');
            rest = after;
        } else if let Some(after) = tail.strip_prefix("}}") {
            out.push('}');
            rest = after;
        } else if tail.starts_with('}') {
            return Err(SubstituteError::Unbalanced(template.to_string()));
        } else {
            let Some(end) = tail.find('}') else {
                return Err(SubstituteError::Unbalanced(template.to_string()));
            };
            let name = &tail[1..end];
            if name.contains('{') {
                return Err(SubstituteError::Unbalanced(template.to_string()));
            }
            let value =
                lookup(name).ok_or_else(|| SubstituteError::UnknownVariable(name.to_string()))?;
            out.push_str(&value);
            rest = &tail[end + 1..];
        }
    }
    out.push_str(rest);
    Ok(out)
}

impl ProcessSpec {
    /// The arguments with every substitution applied.
    ///
    /// # Errors
    /// [`SubstituteError`] for an unknown name or an unbalanced brace (never
    /// for a graph that [`Graph::parse`] accepted).
    pub fn expand_args(&self, vars: &Vars) -> Result<Vec<String>, SubstituteError> {
        self.args
            .iter()
            .map(|a| expand(a, |n| vars.get(n)))
            .collect()
    }

    /// The extra environment with every substitution applied.
    ///
    /// # Errors
    /// As [`ProcessSpec::expand_args`].
    /// The real-time settings are appended (`SGE_RT_*`, `SGE_MLOCKALL`).
    pub fn expand_env(&self, vars: &Vars) -> Result<Vec<(String, String)>, SubstituteError> {
        let mut env: Vec<(String, String)> = self
            .env
            .iter()
            .map(|(k, v)| Ok((k.clone(), expand(v, |n| vars.get(n))?)))
            .collect::<Result<_, SubstituteError>>()?;
        env.extend(self.realtime.env());
        Ok(env)
    }

    /// Whether the binary is given as a path rather than a name to look up
    /// next to `sge`.
    pub fn binary_is_path(&self) -> bool {
        self.binary.contains('/')
    }
}

/// A parsed, validated process graph.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Graph {
    /// The `[defaults]` table (already applied to every process).
    pub defaults: Defaults,
    /// The processes, in start order.
    pub processes: Vec<ProcessSpec>,
}

/// Why a graph file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum GraphLoadError {
    /// The file could not be read.
    #[error("cannot read the graph file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid TOML, or fields of the wrong type or unknown.
    #[error("invalid graph TOML: {0}")]
    Toml(#[from] toml::de::Error),
    /// The graph lists no process.
    #[error("the graph lists no [[process]]")]
    Empty,
    /// Two processes have the same name.
    #[error("two processes are named {0:?}; names must be unique")]
    DuplicateName(String),
    /// A name or binary is empty, or a name has characters other than
    /// ASCII letters, digits, `-` and `_`.
    #[error("process {0:?}: the name must be non-empty ASCII letters, digits, '-' or '_', and binary non-empty")]
    BadName(String),
    /// Backoff values make no sense (zero base, or max below base).
    #[error("process {0:?}: backoff_base_ms must be > 0 and backoff_max_ms >= backoff_base_ms")]
    BadBackoff(String),
    /// A real-time setting is out of range.
    #[error("process {name:?}: {source}")]
    BadRealtime {
        /// The process.
        name: String,
        /// What is wrong.
        source: crate::deploy::rt::RtConfigError,
    },
    /// An edited graph could not be written back as TOML.
    #[error("cannot write the graph as TOML: {0}")]
    Write(#[from] toml::ser::Error),
    /// An argument or environment value has a bad substitution.
    #[error("process {name:?}: {source}")]
    Substitution {
        /// The process.
        name: String,
        /// What is wrong.
        source: SubstituteError,
    },
}

impl Graph {
    /// Parses and validates a graph from TOML text.
    ///
    /// # Errors
    /// [`GraphLoadError`] says what is wrong: TOML syntax, an unknown field,
    /// a duplicate or bad name, bad backoff values, or an unknown
    /// `{substitution}`.
    pub fn parse(text: &str) -> Result<Self, GraphLoadError> {
        let raw: RawGraph = toml::from_str(text)?;
        if raw.process.is_empty() {
            return Err(GraphLoadError::Empty);
        }
        let d = raw.defaults;
        let mut processes: Vec<ProcessSpec> = Vec::with_capacity(raw.process.len());
        for p in raw.process {
            let name_ok = !p.name.is_empty()
                && p.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if !name_ok || p.binary.is_empty() {
                return Err(GraphLoadError::BadName(p.name));
            }
            if processes.iter().any(|q| q.name == p.name) {
                return Err(GraphLoadError::DuplicateName(p.name));
            }
            let base = p.backoff_base_ms.unwrap_or(d.backoff_base_ms);
            let max = p.backoff_max_ms.unwrap_or(d.backoff_max_ms);
            if base == 0 || max < base {
                return Err(GraphLoadError::BadBackoff(p.name));
            }
            // Every template must expand with some values: check the names now.
            let known = |n: &str| VARIABLES.contains(&n).then(String::new);
            for t in p.args.iter().chain(p.env.values()) {
                expand(t, known).map_err(|source| GraphLoadError::Substitution {
                    name: p.name.clone(),
                    source,
                })?;
            }
            let realtime = crate::deploy::rt::Realtime {
                cpu_affinity: p.cpu_affinity,
                sched_fifo_priority: p.sched_fifo_priority,
                mlockall: p.mlockall,
            };
            realtime
                .validate()
                .map_err(|source| GraphLoadError::BadRealtime {
                    name: p.name.clone(),
                    source,
                })?;
            processes.push(ProcessSpec {
                realtime,
                package: p.package.unwrap_or_else(|| p.binary.clone()),
                name: p.name,
                binary: p.binary,
                args: p.args,
                env: p.env,
                restart: p.restart.unwrap_or(d.restart),
                max_restarts: p.max_restarts.unwrap_or(d.max_restarts),
                backoff: Backoff {
                    base: Duration::from_millis(base),
                    max: Duration::from_millis(max),
                    stable_after: Duration::from_millis(
                        p.stable_after_ms.unwrap_or(d.stable_after_ms),
                    ),
                },
                only_in: p.only_in,
                publishes: p
                    .publishes
                    .into_iter()
                    .map(|q| Port {
                        topic: q.topic,
                        type_name: q.type_name,
                        optional: false,
                    })
                    .collect(),
                subscribes: p
                    .subscribes
                    .into_iter()
                    .map(|q| Port {
                        topic: q.topic,
                        type_name: q.type_name,
                        optional: q.optional,
                    })
                    .collect(),
            });
        }
        Ok(Self {
            defaults: d,
            processes,
        })
    }

    /// Reads and parses a graph file.
    ///
    /// # Errors
    /// As [`Graph::parse`], plus [`GraphLoadError::Read`].
    pub fn load(path: &Path) -> Result<Self, GraphLoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| GraphLoadError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text)
    }

    /// The graph shipped with `sge` ([`DEFAULT_GRAPH`]).
    ///
    /// # Errors
    /// Never for the shipped file (a test checks it); the signature is that
    /// of [`Graph::parse`].
    pub fn default_graph() -> Result<Self, GraphLoadError> {
        Self::parse(DEFAULT_GRAPH)
    }

    /// The processes started in `condition`, in order.
    pub fn processes_for(&self, condition: Condition) -> impl Iterator<Item = &ProcessSpec> {
        self.processes
            .iter()
            .filter(move |p| p.only_in.is_none_or(|c| c == condition))
    }

    /// The binaries' file names of the processes started in `condition`
    /// (`sge-core`: the `comm` name of its process), in order.
    pub fn binary_names(&self, condition: Condition) -> Vec<String> {
        self.processes_for(condition)
            .map(|p| {
                Path::new(&p.binary)
                    .file_name()
                    .map_or_else(|| p.binary.clone(), |n| n.to_string_lossy().to_string())
            })
            .collect()
    }
}

/// The graph file `text` with `extra` appended to the arguments of every
/// process named in `names` (e.g. a camera size for a benchmark), checked
/// with [`Graph::parse`]; the rest of the file as it was.
///
/// # Errors
/// [`GraphLoadError`] for a file that does not parse, before or after.
///
/// ```
/// use sge_launch::graph::{with_extra_args, Graph, DEFAULT_GRAPH};
/// let text = with_extra_args(DEFAULT_GRAPH, &["camera"], &["--width", "640"]).unwrap();
/// let g = Graph::parse(&text).unwrap();
/// let camera = g.processes.iter().find(|p| p.name == "camera").unwrap();
/// assert!(camera.args.ends_with(&["--width".to_string(), "640".to_string()]));
/// ```
pub fn with_extra_args(
    text: &str,
    names: &[&str],
    extra: &[&str],
) -> Result<String, GraphLoadError> {
    Graph::parse(text)?;
    let mut g: toml::Value = toml::from_str(text)?;
    if let Some(procs) = g.get_mut("process").and_then(toml::Value::as_array_mut) {
        for p in procs {
            let named = p
                .get("name")
                .and_then(toml::Value::as_str)
                .is_some_and(|n| names.contains(&n));
            if !named {
                continue;
            }
            let args = p.as_table_mut().map(|t| {
                t.entry("args")
                    .or_insert_with(|| toml::Value::Array(Vec::new()))
            });
            if let Some(toml::Value::Array(args)) = args {
                args.extend(extra.iter().map(|a| toml::Value::String((*a).to_string())));
            }
        }
    }
    let out = toml::to_string(&g)?;
    Graph::parse(&out)?;
    Ok(out)
}

#[cfg(test)]
mod tests;
