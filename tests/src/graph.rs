//! [`Graph`]: the processes of one system test, in a private iceoryx2
//! prefix, with a temp folder for logs, checkpoints and summaries, and a
//! `Drop` that stops every process group and removes the prefix's files.
//!
//! # Examples
//!
//! ```no_run
//! use std::time::Duration;
//! use sge_tests::{build, graph::Graph};
//!
//! let mut g = Graph::new("doc");
//! let port = sge_tests::graph::free_udp_port();
//! let vicon = build::bin("sge-vicon");
//! let bind = format!("127.0.0.1:{port}");
//! let prefix = g.prefix().to_string();
//! g.spawn("vicon", &vicon, &["--prefix", &prefix, "--bind", &bind]);
//! std::thread::sleep(Duration::from_millis(500));
//! // Dropping `g` stops vicon and removes the prefix's files.
//! ```

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use crate::procs;

/// A free UDP port on 127.0.0.1 (bound to port 0, then released).
///
/// # Panics
/// If no UDP socket can be bound.
pub fn free_udp_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind a UDP socket");
    s.local_addr().expect("local address").port()
}

/// A free TCP port on 127.0.0.1 (bound to port 0, then released).
///
/// # Panics
/// If no TCP socket can be bound.
pub fn free_tcp_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a TCP socket");
    l.local_addr().expect("local address").port()
}

/// One process of a [`Graph`].
#[derive(Debug)]
pub struct Proc {
    /// The name given to [`Graph::spawn`].
    pub name: String,
    /// The child (leader of its own process group).
    pub child: Child,
    /// Its exit status, once reaped.
    pub status: Option<ExitStatus>,
}

/// The nodes of a prefix ([`Graph::nodes`]).
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Nodes {
    /// `(name, pid)` of the live nodes.
    pub alive: Vec<(String, u32)>,
    /// `(name, pid)` of the dead nodes (stale resources).
    pub dead: Vec<(String, u32)>,
}

/// The processes of one test; see the module docs.
#[derive(Debug)]
pub struct Graph {
    prefix: String,
    dir: PathBuf,
    procs: Vec<Proc>,
    keep_dir: bool,
}

impl Graph {
    /// A graph for test `name`: prefix `sge_st_<pid>_<name>_` (leftover
    /// files of that prefix are removed first) and a fresh temp folder.
    ///
    /// # Panics
    /// If the temp folder cannot be created.
    pub fn new(name: &str) -> Self {
        // iceoryx2's "no config file loaded" warning, once per test binary,
        // is noise here; IOX2_LOG_LEVEL=info brings it back.
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
        let pid = std::process::id();
        let prefix = format!("sge_st_{pid}_{name}_");
        let _ = sge_ipc::remove_prefix_files(&prefix);
        let dir = std::env::temp_dir().join(format!("sge-st-{pid}-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the test folder");
        Self {
            prefix,
            dir,
            procs: Vec::new(),
            keep_dir: false,
        }
    }

    /// Keeps the test folder (logs) after the drop, e.g. when a check is
    /// about to fail outside a panic. It is always kept on panic or when
    /// `SGE_KEEP_TEST_DIR` is set.
    pub fn keep_dir(&mut self) {
        self.keep_dir = true;
    }

    /// The iceoryx2 prefix of this test.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The test's temp folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A file in the test's temp folder.
    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    /// The iceoryx2 config of the prefix.
    ///
    /// # Panics
    /// Never for the prefixes this fixture makes.
    pub fn config(&self) -> iceoryx2::config::Config {
        sge_ipc::prefix::Prefix::new(&self.prefix)
            .expect("valid test prefix")
            .config()
    }

    /// The nodes of the prefix: `(name, pid)` of the live ones and of the
    /// dead ones (`sge_ipc::list_nodes`).
    ///
    /// # Panics
    /// If the nodes cannot be listed.
    pub fn nodes(&self) -> Nodes {
        let mut n = Nodes::default();
        for node in sge_ipc::list_nodes(&self.config()).expect("list the prefix's nodes") {
            let entry = (node.name, node.pid.unwrap_or(0));
            if node.alive {
                n.alive.push(entry);
            } else {
                n.dead.push(entry);
            }
        }
        n
    }

    /// Starts `sge run` as process `run` on the graph file `graph_toml`
    /// (written to `graph.toml`) in this test's prefix, with its summary to
    /// `summary.json`, its run folder `run/`, a free Vicon port, no build,
    /// and `extra` arguments; returns its pid.
    pub fn start_run(&mut self, graph_toml: &str, extra: &[&str]) -> u32 {
        let graph = self.path("graph.toml");
        std::fs::write(&graph, graph_toml).expect("write the test's graph file");
        let json = self.path("summary.json");
        let run_dir = self.path("run");
        let prefix = self.prefix.clone();
        let mut args = vec![
            "run",
            "--graph",
            graph.to_str().expect("UTF-8 temp folder"),
            "--prefix",
            &prefix,
            "--json",
            json.to_str().expect("UTF-8 temp folder"),
            "--run-dir",
            run_dir.to_str().expect("UTF-8 temp folder"),
            "--vicon-port",
            "0",
            "--no-build",
        ];
        args.extend_from_slice(extra);
        let sge = crate::build::bin("sge");
        self.spawn("run", &sge, &args)
    }

    /// A node of the test itself in the prefix (for test-side subscribers).
    ///
    /// # Panics
    /// If the node cannot be created.
    pub fn node(&self, name: &str) -> sge_ipc::IpcNode {
        sge_ipc::node(name, &self.config()).expect("create the test's node")
    }

    /// Starts `program` with `args` as process `name`: its own process
    /// group, `SGE_IOX2_PREFIX` set, stdout and stderr to `<name>.log` in
    /// the test folder. Returns its pid.
    ///
    /// # Panics
    /// If the process cannot be started.
    pub fn spawn(&mut self, name: &str, program: &Path, args: &[&str]) -> u32 {
        let log = File::create(self.path(&format!("{name}.log"))).expect("create the log");
        let err = log.try_clone().expect("clone the log");
        let child = Command::new(program)
            .args(args)
            .env("SGE_IOX2_PREFIX", &self.prefix)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .process_group(0)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        let pid = child.id();
        self.procs.push(Proc {
            name: name.into(),
            child,
            status: None,
        });
        pid
    }

    fn find(&mut self, name: &str) -> &mut Proc {
        self.procs
            .iter_mut()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("no process {name} in this graph"))
    }

    /// The pid of process `name`.
    ///
    /// # Panics
    /// If there is no such process.
    pub fn pid(&mut self, name: &str) -> u32 {
        self.find(name).child.id()
    }

    /// Waits up to `timeout` for process `name` to exit; its status, or
    /// `None` if it still runs.
    ///
    /// # Panics
    /// If there is no such process.
    pub fn wait(&mut self, name: &str, timeout: Duration) -> Option<ExitStatus> {
        let p = self.find(name);
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = p.status {
                return Some(s);
            }
            if let Ok(Some(s)) = p.child.try_wait() {
                p.status = Some(s);
                return Some(s);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Sends `sig` to process `name` (not its group).
    ///
    /// # Panics
    /// If there is no such process.
    pub fn signal(&mut self, name: &str, sig: i32) {
        let pid = self.pid(name);
        procs::signal(pid, sig);
    }

    /// The log of process `name` so far (empty if unreadable).
    pub fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(&format!("{name}.log"))).unwrap_or_default()
    }

    /// Stops every process still running: SIGTERM to each group, up to
    /// `grace` for them to end, SIGKILL to the rest, reap all.
    pub fn stop(&mut self, grace: Duration) {
        let live: Vec<usize> = (0..self.procs.len())
            .filter(|&i| self.procs[i].status.is_none())
            .collect();
        for &i in &live {
            let pgid = self.procs[i].child.id();
            procs::signal_group(pgid, libc::SIGTERM);
        }
        let end = Instant::now() + grace;
        for &i in &live {
            let p = &mut self.procs[i];
            while p.status.is_none() && Instant::now() < end {
                if let Ok(Some(s)) = p.child.try_wait() {
                    p.status = Some(s);
                } else {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
        for &i in &live {
            let p = &mut self.procs[i];
            procs::signal_group(p.child.id(), libc::SIGKILL);
            if p.status.is_none() {
                p.status = p.child.wait().ok();
            }
        }
    }
}

impl Drop for Graph {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(3));
        let _ = sge_ipc::remove_stale_nodes(&self.config());
        let _ = sge_ipc::remove_prefix_files(&self.prefix);
        if self.keep_dir
            || std::thread::panicking()
            || std::env::var_os("SGE_KEEP_TEST_DIR").is_some()
        {
            eprintln!("sge-tests: logs kept in {}", self.dir.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}
