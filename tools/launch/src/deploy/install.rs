//! `sge install-service [--user|--system]`: writes a systemd unit that runs
//! `sge run --graph robot` (docs/deploy.md, "Install the service").
//!
//! The unit restarts the run on failure, logs to journald, keeps the
//! core's checkpoint in the unit's state directory (`StateDirectory=`,
//! `%S/<name>/checkpoint.bin`: /var/lib/<name> for the system unit,
//! ~/.local/state/<name> for a user unit) and the process logs in its
//! logs directory. The system unit also grants what the graph's real-time
//! settings need (`CAP_SYS_NICE`, `CAP_IPC_LOCK`, `LimitRTPRIO`,
//! `LimitMEMLOCK`); a user unit cannot raise them (docs/deploy.md says how).
//!
//! ```
//! use std::path::Path;
//! use sge_launch::deploy::install::{unit_text, UnitSpec, Scope};
//! let spec = UnitSpec {
//!     name: "sge-robot".into(),
//!     scope: Scope::System,
//!     sge: "/opt/sge/bin/sge".into(),
//!     graph: "robot".into(),
//!     user: Some("robot".into()),
//!     condition: "guide".into(),
//! };
//! let unit = unit_text(&spec);
//! assert!(unit.contains("ExecStart=/opt/sge/bin/sge run --graph robot"));
//! assert!(unit.contains("StateDirectory=sge-robot"));
//! assert!(unit.contains("Restart=on-failure"));
//! ```

use std::path::{Path, PathBuf};
use std::process::Command;

/// System or user unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scope {
    /// /etc/systemd/system, started at boot (`systemctl`).
    System,
    /// ~/.config/systemd/user, started with the user's session (`systemctl --user`).
    User,
}

/// The options of `sge install-service`.
#[derive(Debug, Clone, clap::Args)]
pub struct InstallArgs {
    /// A user unit (~/.config/systemd/user; the default).
    #[arg(long, conflicts_with = "system")]
    pub user: bool,
    /// A system unit (/etc/systemd/system; needs root to write).
    #[arg(long)]
    pub system: bool,
    /// The unit's name (NAME.service).
    #[arg(long, default_value = "sge-robot")]
    pub name: String,
    /// The graph to run: `robot` (shipped) or a file (made absolute).
    #[arg(long, default_value = "robot")]
    pub graph: String,
    /// The condition of the run.
    #[arg(long, default_value = "guide")]
    pub condition: String,
    /// The user a system unit runs as (default: $SUDO_USER, else $USER).
    #[arg(long)]
    pub run_as: Option<String>,
    /// The `sge` executable the unit starts (default: this one); the service
    /// binaries must be next to it.
    #[arg(long)]
    pub sge: Option<PathBuf>,
    /// Write the unit here instead of the systemd folder.
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Print the unit on stdout, write nothing.
    #[arg(long)]
    pub print: bool,
    /// Do not run `systemd-analyze verify` on the written unit.
    #[arg(long)]
    pub no_verify: bool,
}

/// What the unit runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnitSpec {
    /// The unit's name, without `.service`.
    pub name: String,
    /// System or user.
    pub scope: Scope,
    /// The `sge` executable (absolute).
    pub sge: PathBuf,
    /// `robot` or an absolute graph file.
    pub graph: String,
    /// `User=` of a system unit.
    pub user: Option<String>,
    /// `self` or `guide`.
    pub condition: String,
}

/// Quotes a word for a systemd command line if it needs it.
fn quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "/._-+:=@,".contains(c))
    {
        s.to_string()
    } else {
        format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
    }
}

/// The unit file's text.
pub fn unit_text(spec: &UnitSpec) -> String {
    let n = &spec.name;
    let sge = quote(&spec.sge.display().to_string());
    let mut u = format!(
        "# Written by `sge install-service` (docs/deploy.md).\n\
         [Unit]\n\
         Description=SGE robot runtime ({n}: sge run --graph {graph})\n\
         {network}\
         # Stop restarting after 5 failures in 5 minutes (see `journalctl {journal}-u {n}`).\n\
         StartLimitIntervalSec=300\n\
         StartLimitBurst=5\n\
         \n\
         [Service]\n\
         Type=simple\n\
         # The checkpoint lives in the state directory (%S/{n}); process logs in %L/{n}.\n\
         StateDirectory={n}\n\
         LogsDirectory={n}\n\
         WorkingDirectory=%S/{n}\n\
         ExecStart={sge} run --graph {graph} --condition {cond} --no-build --quiet \
         --checkpoint %S/{n}/checkpoint.bin --run-dir %L/{n} --json %L/{n}/summary.json\n\
         Restart=on-failure\n\
         RestartSec=5\n\
         # sge run stops its processes on SIGTERM (grace 3 s), then exits.\n\
         KillMode=mixed\n\
         TimeoutStopSec=20\n\
         StandardOutput=journal\n\
         StandardError=journal\n\
         SyslogIdentifier={n}\n\
         Environment=RUST_LOG=info\n\
         LimitNOFILE=65536\n",
        graph = quote(&spec.graph),
        cond = quote(&spec.condition),
        // A user manager has no network-online.target: the ordering would
        // do nothing there.
        network = match spec.scope {
            Scope::System => "After=network-online.target\nWants=network-online.target\n",
            Scope::User => "",
        },
        journal = match spec.scope {
            Scope::System => "",
            Scope::User => "--user ",
        },
    );
    if spec.scope == Scope::System {
        if let Some(user) = &spec.user {
            u += &format!("User={}\n", quote(user));
        }
        u += "# Camera and microphone.\n\
              SupplementaryGroups=video audio\n\
              # The graph's real-time settings: SCHED_FIFO and mlockall.\n\
              AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK\n\
              LimitRTPRIO=99\n\
              LimitMEMLOCK=infinity\n";
    }
    u += &format!(
        "\n[Install]\nWantedBy={}\n",
        match spec.scope {
            Scope::System => "multi-user.target",
            Scope::User => "default.target",
        }
    );
    u
}

/// The warnings of a user unit for `graph`: each process that asks for
/// `SCHED_FIFO` or `mlockall`, which a user manager cannot grant (no
/// `AmbientCapabilities`, `LimitRTPRIO`, `LimitMEMLOCK` there). Empty for
/// a system unit, or a graph without real-time settings.
pub fn realtime_warnings(scope: Scope, graph: &crate::graph::Graph) -> Vec<String> {
    if scope == Scope::System {
        return Vec::new();
    }
    graph
        .processes
        .iter()
        .filter_map(|p| {
            let mut asks = Vec::new();
            if let Some(prio) = p.realtime.sched_fifo_priority {
                asks.push(format!("SCHED_FIFO priority {prio}"));
            }
            if p.realtime.mlockall {
                asks.push("mlockall".to_string());
            }
            (!asks.is_empty()).then(|| {
                format!(
                    "warning: process {} asks for {}, which a user unit cannot grant \
                     (sge run refuses to start without it): use --system, or raise the \
                     user's limits (docs/deploy.md)",
                    p.name,
                    asks.join(" and ")
                )
            })
        })
        .collect()
}

/// Why `sge install-service` failed.
#[derive(Debug, thiserror::Error)]
pub enum InstallError {
    /// `--name` is not a unit name.
    #[error("--name {0:?}: use letters, digits, - _ . @")]
    Name(String),
    /// `--condition` is neither `self` nor `guide`.
    #[error("--condition must be self or guide, got {0:?}")]
    Condition(String),
    /// A user unit needs a home folder.
    #[error("no $HOME (nor $XDG_CONFIG_HOME) for a user unit: pass --output FILE or --system")]
    NoHome,
    /// This executable, or the one given, cannot be found.
    #[error("the sge executable {path}: {source}; pass --sge PATH")]
    Executable {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The graph file cannot be found.
    #[error("the graph file {path}: {source}")]
    GraphFile {
        /// The path given.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The graph file is unusable.
    #[error(transparent)]
    Graph(#[from] crate::graph::GraphLoadError),
    /// The unit could not be written.
    #[error("cannot write {path}: {source}; run with sudo for --system, or pass --output FILE")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `systemd-analyze verify` found problems.
    #[error("systemd-analyze verify {path}:\n{problems}")]
    Verify {
        /// The unit file.
        path: PathBuf,
        /// What it said.
        problems: String,
    },
}

/// Where a unit of `scope` named `name` goes.
///
/// # Errors
/// [`InstallError::NoHome`] for a user unit without a home folder.
pub fn unit_path(scope: Scope, name: &str) -> Result<PathBuf, InstallError> {
    Ok(match scope {
        Scope::System => PathBuf::from("/etc/systemd/system").join(format!("{name}.service")),
        Scope::User => {
            let base = match std::env::var_os("XDG_CONFIG_HOME") {
                Some(d) => PathBuf::from(d),
                None => PathBuf::from(std::env::var_os("HOME").ok_or(InstallError::NoHome)?)
                    .join(".config"),
            };
            base.join("systemd/user").join(format!("{name}.service"))
        }
    })
}

/// The result of `systemd-analyze verify`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verified {
    /// It accepted the unit (a note on how it was verified, or empty).
    Ok(String),
    /// It reported problems (its output).
    Problems(String),
    /// Not installed, with the reason.
    Skipped(String),
}

/// Runs `systemd-analyze [--user] verify FILE`. A user unit where no user
/// manager runs (a container, a login without a session) is verified in
/// system mode, which checks the same syntax and executables.
pub fn verify(path: &Path, scope: Scope) -> Verified {
    match verify_as(path, scope == Scope::User) {
        Verified::Problems(p)
            if scope == Scope::User && p.contains("Failed to initialize manager") =>
        {
            match verify_as(path, false) {
                Verified::Ok(_) => {
                    Verified::Ok(" (in system mode: no user manager runs here)".into())
                }
                v => v,
            }
        }
        v => v,
    }
}

fn verify_as(path: &Path, user: bool) -> Verified {
    let mut cmd = Command::new("systemd-analyze");
    if user {
        cmd.arg("--user");
    }
    cmd.arg("verify").arg(path);
    match cmd.output() {
        Err(e) => Verified::Skipped(format!(
            "systemd-analyze not available ({e}); apt-get install systemd"
        )),
        Ok(out) => {
            let text = format!(
                "{}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            // Lines about other units (the host's own) are not ours.
            let file = path
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default();
            let ours: Vec<&str> = text
                .lines()
                .filter(|l| l.contains(&file) || l.contains(&path.display().to_string()))
                .collect();
            if out.status.success() && ours.is_empty() {
                Verified::Ok(String::new())
            } else if ours.is_empty() {
                Verified::Problems(text.trim().to_string())
            } else {
                Verified::Problems(ours.join("\n"))
            }
        }
    }
}

/// Runs `sge install-service`.
///
/// # Errors
/// [`InstallError`]: the executable or graph cannot be found, the unit
/// cannot be written, or `systemd-analyze verify` reports problems.
pub fn command(args: &InstallArgs) -> Result<(), InstallError> {
    let scope = if args.system {
        Scope::System
    } else {
        Scope::User
    };
    let valid_name = !args.name.is_empty()
        && args
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.@".contains(c));
    if !valid_name {
        return Err(InstallError::Name(args.name.clone()));
    }
    let exe_error = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| InstallError::Executable { path, source }
    };
    let sge = match &args.sge {
        Some(p) => p.clone(),
        None => std::env::current_exe().map_err(exe_error(std::path::Path::new("sge")))?,
    };
    let sge = std::fs::canonicalize(&sge).map_err(exe_error(&sge))?;
    let (graph, loaded) = if args.graph == "robot" || args.graph == "default" {
        (
            args.graph.clone(),
            super::load_graph(Path::new(&args.graph))?,
        )
    } else {
        let p = std::fs::canonicalize(&args.graph).map_err(|source| InstallError::GraphFile {
            path: args.graph.clone(),
            source,
        })?;
        let loaded = super::load_graph(&p)?;
        (p.display().to_string(), loaded)
    };
    for w in realtime_warnings(scope, &loaded) {
        eprintln!("sge install-service: {w}");
    }
    if args.condition != "self" && args.condition != "guide" {
        return Err(InstallError::Condition(args.condition.clone()));
    }
    let user = args
        .run_as
        .clone()
        .or_else(|| std::env::var("SUDO_USER").ok())
        .or_else(|| std::env::var("USER").ok());
    let spec = UnitSpec {
        name: args.name.clone(),
        scope,
        sge,
        graph,
        user,
        condition: args.condition.clone(),
    };
    let text = unit_text(&spec);
    if args.print {
        print!("{text}");
        return Ok(());
    }
    let path = match &args.output {
        Some(p) => p.clone(),
        None => unit_path(scope, &args.name)?,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| InstallError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(&path, &text).map_err(|source| InstallError::Write {
        path: path.clone(),
        source,
    })?;
    println!("wrote {}", path.display());
    if !args.no_verify {
        match verify(&path, scope) {
            Verified::Ok(note) => println!("systemd-analyze verify: ok{note}"),
            Verified::Skipped(why) => println!("systemd-analyze verify skipped: {why}"),
            Verified::Problems(problems) => {
                return Err(InstallError::Verify { path, problems });
            }
        }
    }
    let ctl = match scope {
        Scope::System => "systemctl",
        Scope::User => "systemctl --user",
    };
    println!(
        "next: {ctl} daemon-reload && {ctl} enable --now {n}; logs: journalctl {u}-u {n} -f",
        n = args.name,
        u = if scope == Scope::User { "--user " } else { "" }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(scope: Scope) -> UnitSpec {
        UnitSpec {
            name: "sge-robot".into(),
            scope,
            sge: "/opt/sge bin/sge".into(),
            graph: "/etc/sge/robot.toml".into(),
            user: Some("lab".into()),
            condition: "self".into(),
        }
    }

    #[test]
    fn the_system_unit_grants_realtime_and_the_user_unit_does_not() {
        let s = unit_text(&spec(Scope::System));
        assert!(
            s.contains(
                "ExecStart=\"/opt/sge bin/sge\" run --graph /etc/sge/robot.toml --condition self"
            ),
            "{s}"
        );
        assert!(s.contains("--checkpoint %S/sge-robot/checkpoint.bin"));
        assert!(s.contains("User=lab\n"));
        assert!(s.contains("AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK"));
        assert!(s.contains("WantedBy=multi-user.target"));
        let u = unit_text(&spec(Scope::User));
        assert!(!u.contains("User=") && !u.contains("LimitRTPRIO"), "{u}");
        assert!(u.contains("WantedBy=default.target"));
        assert!(u.contains("StandardOutput=journal"));
    }

    #[test]
    fn the_user_unit_has_no_network_target_and_tells_journalctl_user() {
        let u = unit_text(&spec(Scope::User));
        assert!(!u.contains("network-online.target"), "{u}");
        assert!(u.contains("`journalctl --user -u sge-robot`"), "{u}");
        let s = unit_text(&spec(Scope::System));
        assert!(s.contains("After=network-online.target\nWants=network-online.target\n"));
        assert!(s.contains("`journalctl -u sge-robot`"), "{s}");
    }

    #[test]
    fn a_user_unit_warns_about_realtime_it_cannot_grant() {
        let g = crate::graph::Graph::parse(
            r#"
            [[process]]
            name = "motor"
            binary = "/bin/true"
            sched_fifo_priority = 50
            mlockall = true
            [[process]]
            name = "plain"
            binary = "/bin/true"
            "#,
        )
        .unwrap();
        let w = realtime_warnings(Scope::User, &g);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("process motor asks for SCHED_FIFO priority 50 and mlockall"),
            "{}",
            w[0]
        );
        assert!(w[0].contains("--system"), "{}", w[0]);
        assert!(realtime_warnings(Scope::System, &g).is_empty());
        let plain =
            crate::graph::Graph::parse("[[process]]\nname = \"plain\"\nbinary = \"/bin/true\"\n")
                .unwrap();
        assert!(realtime_warnings(Scope::User, &plain).is_empty());
    }

    #[test]
    fn verify_reports_a_broken_unit() {
        let dir = std::env::temp_dir().join(format!("sge-verify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("broken.service");
        std::fs::write(
            &p,
            "[Service]\nExecStart=/nonexistent/sge run\nRestart=sometimes\n",
        )
        .unwrap();
        let v = verify(&p, Scope::System);
        std::fs::remove_dir_all(&dir).unwrap();
        match v {
            Verified::Skipped(why) => println!("skipped: {why}"),
            Verified::Problems(p) => assert!(p.contains("/nonexistent/sge"), "{p}"),
            Verified::Ok(_) => panic!("systemd-analyze accepted a broken unit"),
        }
    }

    #[test]
    fn words_are_quoted_only_when_needed() {
        assert_eq!(quote("/usr/bin/sge"), "/usr/bin/sge");
        assert_eq!(quote("a b"), "\"a b\"");
        assert_eq!(quote("say \"hi\""), "\"say \\\"hi\\\"\"");
    }

    #[test]
    fn the_unit_paths_follow_the_scope() {
        assert_eq!(
            unit_path(Scope::System, "x").unwrap(),
            PathBuf::from("/etc/systemd/system/x.service")
        );
        assert!(unit_path(Scope::User, "x")
            .unwrap()
            .ends_with("systemd/user/x.service"));
    }
}
