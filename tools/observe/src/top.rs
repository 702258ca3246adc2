//! `sge top`: a live terminal view of a running graph (ratatui).
//!
//! Three panels, refreshed twice a second:
//! - processes: every live iceoryx2 node of the prefix with its pid, CPU
//!   (from `/proc/PID/stat`, over the last refresh), RSS (`/proc/PID/statm`)
//!   and the restarts seen while `sge top` runs (a node name whose pid
//!   changed);
//! - topics: every fixed-size topic with its rate, its pipeline latency
//!   (publish − born, from the sample headers), transport latency
//!   (receive − publish), the age of its last sample and the gaps in its
//!   sequence numbers, over the last two seconds (the camera frame topics
//!   are not tapped: their two subscriber slots belong to their consumers
//!   and a recorder);
//! - learner: the drives, the behavior, the last action and cue, the task
//!   count, from `sge/learner/event` and `sge/face/cue`.
//!
//! `q`, Esc or Ctrl-C quits. `--snapshot S` prints one frame after S
//! seconds as plain text instead (no terminal needed: scripts and tests).
//!
//! # Examples
//!
//! ```
//! use ratatui::{backend::TestBackend, Terminal};
//! use sge_observe::top::{render, LearnerView, ProcessRow, TopState, TopicRow};
//!
//! let state = TopState {
//!     prefix: "demo_".into(),
//!     elapsed_s: 12.0,
//!     processes: vec![ProcessRow { name: "sge-core".into(), pid: 42, cpu_pct: 3.5, rss_mb: 12.25, restarts: 1 }],
//!     topics: vec![TopicRow { service: "sge/mocap/frame".into(), rate_hz: 100.0, ..TopicRow::default() }],
//!     learner: LearnerView { novelty: 0.75, mastery: 0.25, behavior: "Explore".into(), ..LearnerView::default() },
//!     notes: vec![],
//! };
//! let mut terminal = Terminal::new(TestBackend::new(110, 30)).unwrap();
//! terminal.draw(|f| render(f, &state)).unwrap();
//! let screen = terminal.backend().to_string();
//! assert!(screen.contains("sge-core"));
//! assert!(screen.contains("100.0"));
//! assert!(screen.contains("Explore"));
//! ```

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table};
use ratatui::Frame;
use sge_types::services::{PayloadKind, TOPICS};
use sge_types::{FaceCue, LearnerEvent, LearnerEventKind};

use super::hz::{RateStats, WatchError};
use super::{Observer, Tap};
use crate::decode::Wire;

/// One process row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProcessRow {
    /// The iceoryx2 node name.
    pub name: String,
    /// Its pid.
    pub pid: u32,
    /// CPU over the last refresh, % of one core.
    pub cpu_pct: f64,
    /// Resident memory, MiB.
    pub rss_mb: f64,
    /// Restarts seen by `sge top` (the pid of the name changed).
    pub restarts: u32,
}

/// One topic row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TopicRow {
    /// The service name.
    pub service: String,
    /// Received rate, Hz.
    pub rate_hz: f64,
    /// Mean publish − born, ms.
    pub pipeline_ms: f64,
    /// Mean receive − publish, µs.
    pub transport_us: f64,
    /// Age of the last sample, ms (`NaN`: none yet).
    pub age_ms: f64,
    /// Sequence gaps.
    pub gaps: u64,
    /// Samples since `sge top` started.
    pub total: u64,
    /// Why the topic is not shown, if it is not.
    pub note: String,
}

/// The learner panel.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearnerView {
    /// Novelty drive.
    pub novelty: f32,
    /// Mastery drive.
    pub mastery: f32,
    /// The behavior last selected.
    pub behavior: String,
    /// The last action completed.
    pub last_action: String,
    /// The last transparency cue.
    pub last_cue: String,
    /// Tasks the learner has.
    pub task_count: u32,
    /// Learner events seen.
    pub events: u64,
}

/// Everything a frame shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TopState {
    /// The prefix.
    pub prefix: String,
    /// Seconds since `sge top` started.
    pub elapsed_s: f64,
    /// The processes.
    pub processes: Vec<ProcessRow>,
    /// The topics.
    pub topics: Vec<TopicRow>,
    /// The learner.
    pub learner: LearnerView,
    /// Warnings (a failed subscriber, bad samples).
    pub notes: Vec<String>,
}

fn ms(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{v:.1}")
    }
}

/// Draws `state` into the frame.
pub fn render(f: &mut Frame<'_>, state: &TopState) {
    let [head, procs, topics, learner] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(state.processes.len() as u16 + 3),
        Constraint::Min(5),
        Constraint::Length(4 + state.notes.len().min(3) as u16),
    ])
    .areas(f.area());
    f.render_widget(
        Paragraph::new(format!(
            "sge top — prefix {}  {:.0} s  (q quits)",
            state.prefix, state.elapsed_s
        ))
        .style(Style::default().add_modifier(Modifier::BOLD)),
        head,
    );
    render_processes(f, state, procs);
    render_topics(f, state, topics);
    render_learner(f, state, learner);
}

/// Draws the processes panel into `area`.
fn render_processes(f: &mut Frame<'_>, state: &TopState, area: Rect) {
    let bold = Style::default().add_modifier(Modifier::BOLD);
    let rows = state.processes.iter().map(|p| {
        Row::new(vec![
            p.name.clone(),
            p.pid.to_string(),
            format!("{:.1}", p.cpu_pct),
            format!("{:.1}", p.rss_mb),
            p.restarts.to_string(),
        ])
    });
    f.render_widget(
        Table::new(
            rows,
            [
                Constraint::Length(24),
                Constraint::Length(8),
                Constraint::Length(7),
                Constraint::Length(9),
                Constraint::Length(9),
            ],
        )
        .header(Row::new(["process", "pid", "CPU %", "RSS MiB", "restarts"]).style(bold))
        .block(Block::default().borders(Borders::ALL).title("processes")),
        area,
    );
}

/// Draws the topics panel into `area`: a topic not shown has dashes and
/// its note.
fn render_topics(f: &mut Frame<'_>, state: &TopState, area: Rect) {
    let bold = Style::default().add_modifier(Modifier::BOLD);
    let rows = state.topics.iter().map(|t| {
        if t.note.is_empty() {
            Row::new(vec![
                t.service.clone(),
                format!("{:.1}", t.rate_hz),
                ms(t.pipeline_ms),
                format!("{:.0}", t.transport_us),
                ms(t.age_ms),
                t.gaps.to_string(),
                t.total.to_string(),
                String::new(),
            ])
        } else {
            let mut cells = vec![t.service.clone()];
            cells.extend(std::iter::repeat_n("-".to_string(), 6));
            cells.push(t.note.clone());
            Row::new(cells)
        }
    });
    f.render_widget(
        Table::new(
            rows,
            [
                Constraint::Length(24),
                Constraint::Length(8),
                Constraint::Length(12),
                Constraint::Length(13),
                Constraint::Length(10),
                Constraint::Length(6),
                Constraint::Length(9),
                Constraint::Min(10),
            ],
        )
        .header(
            Row::new([
                "topic",
                "Hz",
                "pipeline ms",
                "transport µs",
                "age ms",
                "gaps",
                "samples",
                "note",
            ])
            .style(bold),
        )
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title("topics (last 2 s)"),
        ),
        area,
    );
}

/// Draws the learner panel into `area`, with the first three notes.
fn render_learner(f: &mut Frame<'_>, state: &TopState, area: Rect) {
    let l = &state.learner;
    let mut lines = vec![
        Line::from(format!(
            "novelty {:.3}  mastery {:.3}  behavior {}  tasks {}  events {}",
            l.novelty,
            l.mastery,
            if l.behavior.is_empty() {
                "-"
            } else {
                &l.behavior
            },
            l.task_count,
            l.events
        )),
        Line::from(format!(
            "last action {}  last cue {}",
            if l.last_action.is_empty() {
                "-"
            } else {
                &l.last_action
            },
            if l.last_cue.is_empty() {
                "-"
            } else {
                &l.last_cue
            }
        )),
    ];
    lines.extend(
        state
            .notes
            .iter()
            .take(3)
            .map(|n| Line::from(format!("! {n}"))),
    );
    f.render_widget(
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title("learner")),
        area,
    );
}

/// The options of `sge top`.
#[derive(Debug, Clone, clap::Args)]
pub struct TopArgs {
    /// The iceoryx2 prefix of the graph (default: env SGE_IOX2_PREFIX, else sge_).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Print one frame as text after this many seconds and exit (no terminal needed).
    #[arg(long)]
    pub snapshot: Option<f64>,
    /// Width of the `--snapshot` frame.
    #[arg(long, default_value_t = 110)]
    pub width: u16,
}

/// CPU ticks (user + system) and RSS (MiB) of a process, from /proc.
pub fn proc_sample(pid: u32) -> Option<(u64, f64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesized command name; utime, stime are 14, 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    let statm = std::fs::read_to_string(format!("/proc/{pid}/statm")).ok()?;
    let pages: f64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some((ticks, pages * page_size() / (1024.0 * 1024.0)))
}

fn page_size() -> f64 {
    // SAFETY: sysconf has no preconditions.
    #[allow(unsafe_code)]
    let p = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    if p > 0 {
        p as f64
    } else {
        4096.0
    }
}

/// Clock ticks per second of /proc's CPU times.
pub fn ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions.
    #[allow(unsafe_code)]
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 {
        t as f64
    } else {
        100.0
    }
}

/// A topic's rate in `sge top`: samples over wall time, across the
/// current window and the one before it (2 to 4 s), so that a new window
/// is not a rate of a fraction of a second, and a burst of samples
/// microseconds apart is counted as the few samples it is (issue 23).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlidingRate {
    /// The previous window: samples and length, ns.
    prev: Option<(u64, u64)>,
}

impl SlidingRate {
    /// The rate, Hz, of `in_window` samples over the current window that
    /// started at `start_ns`, up to `now_ns`, and the previous window.
    pub fn rate_hz(&self, in_window: u64, start_ns: u64, now_ns: u64) -> f64 {
        let (n0, len0) = self.prev.unwrap_or((0, 0));
        let len = len0 + now_ns.saturating_sub(start_ns);
        if len == 0 {
            return 0.0;
        }
        (n0 + in_window) as f64 / len as f64 * 1e9
    }

    /// The current window (`in_window` samples from `start_ns` to
    /// `now_ns`) becomes the previous one.
    pub fn roll(&mut self, in_window: u64, start_ns: u64, now_ns: u64) {
        self.prev = Some((in_window, now_ns.saturating_sub(start_ns)));
    }
}

/// One topic `sge top` subscribed to.
struct Tapped {
    tap: Box<dyn Tap>,
    /// Over the current window.
    stats: RateStats,
    /// The rate across this window and the previous one.
    rate: SlidingRate,
    total: u64,
    invalid: u64,
    /// When the tap was opened: older samples (a state topic's history)
    /// count, but not in the rates and latencies.
    opened_ns: u64,
}

/// Collects the state of `sge top` from the graph.
pub struct Collector {
    obs: Observer,
    taps: Vec<Tapped>,
    missing: Vec<(&'static str, String)>,
    last_open: Instant,
    cpu: HashMap<String, (u32, u64, Instant, u32)>,
    state: TopState,
    t0: Instant,
    window_start: Instant,
    /// `window_start` on the samples' clock ([`sge_ipc::now_ns`]).
    window_start_ns: u64,
}

impl std::fmt::Debug for Collector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Collector").finish_non_exhaustive()
    }
}

impl Collector {
    /// Opens every fixed-size topic that exists (the others are retried).
    ///
    /// # Errors
    /// [`WatchError`] if the node cannot be created.
    pub fn new(prefix: Option<&str>) -> Result<Self, WatchError> {
        let obs = Observer::new(&format!("sge-top-{}", std::process::id()), prefix)?;
        let now = Instant::now();
        let mut c = Self {
            state: TopState {
                prefix: obs.prefix().to_string(),
                ..TopState::default()
            },
            obs,
            taps: Vec::new(),
            missing: TOPICS
                .iter()
                .filter(|t| t.payload_kind == PayloadKind::Fixed)
                .map(|t| (t.service, String::new()))
                .collect(),
            last_open: now,
            cpu: HashMap::new(),
            t0: now,
            window_start: now,
            window_start_ns: sge_ipc::now_ns(),
        };
        c.open_missing();
        Ok(c)
    }

    fn open_missing(&mut self) {
        self.last_open = Instant::now();
        let mut still = Vec::new();
        for (service, _) in std::mem::take(&mut self.missing) {
            match self.obs.tap(service) {
                Ok(tap) => self.taps.push(Tapped {
                    tap,
                    // A tap opened within a window counts from its opening.
                    stats: RateStats::since(sge_ipc::now_ns()),
                    rate: SlidingRate::default(),
                    total: 0,
                    invalid: 0,
                    opened_ns: sge_ipc::now_ns(),
                }),
                Err(e) => still.push((service, e.to_string())),
            }
        }
        self.missing = still;
    }

    /// Drains every tap (call at least every 30 ms: mocap buffers 4
    /// samples at 100 Hz).
    pub fn drain(&mut self) {
        if self.last_open.elapsed() > Duration::from_secs(1) && !self.missing.is_empty() {
            self.open_missing();
        }
        let now = sge_ipc::now_ns();
        let learner = &mut self.state.learner;
        let mut notes = Vec::new();
        for t in &mut self.taps {
            let service = t.tap.info().service;
            let (stats, total, invalid, opened) =
                (&mut t.stats, &mut t.total, &mut t.invalid, t.opened_ns);
            let r = t.tap.drain(&mut |s| {
                if s.header.published_at_ns >= opened {
                    stats.push(&s.header, now);
                }
                *total += 1;
                if service == sge_types::services::LEARNER_EVENT {
                    match LearnerEvent::from_bytes(s.payload) {
                        Ok(e) if e.problems().is_empty() => learner_event(learner, &e),
                        _ => *invalid += 1,
                    }
                } else if service == sge_types::services::FACE_CUE {
                    match FaceCue::from_bytes(s.payload).map(|c| c.cue()) {
                        Ok(Ok(cue)) => learner.last_cue = cue.name().to_string(),
                        _ => *invalid += 1,
                    }
                }
            });
            if let Err(e) = r {
                notes.push(e.to_string());
            }
            if *invalid > 0 {
                notes.push(format!("{service}: {invalid} samples with bad values"));
            }
        }
        notes.dedup();
        self.state.notes = notes;
    }

    /// Updates the process and topic rows (call about twice a second).
    pub fn refresh(&mut self) -> &TopState {
        self.state.elapsed_s = self.t0.elapsed().as_secs_f64();
        let now_ns = sge_ipc::now_ns();
        let mut topics: Vec<TopicRow> = self
            .taps
            .iter()
            .map(|t| {
                let r = t.stats.report(now_ns);
                let start = self.window_start_ns.max(t.opened_ns);
                TopicRow {
                    service: t.tap.info().service.to_string(),
                    rate_hz: t.rate.rate_hz(t.stats.in_window(), start, now_ns),
                    pipeline_ms: if r.samples > 0 {
                        r.pipeline_ms_mean
                    } else {
                        f64::NAN
                    },
                    transport_us: r.transport_us_mean,
                    age_ms: r.age_ms,
                    gaps: r.gaps,
                    total: t.total,
                    note: String::new(),
                }
            })
            .collect();
        for (service, why) in &self.missing {
            let note = if why.contains("no such topic") {
                "not published (yet)".to_string()
            } else {
                why.clone()
            };
            topics.push(TopicRow {
                service: service.to_string(),
                note,
                ..TopicRow::default()
            });
        }
        for t in TOPICS
            .iter()
            .filter(|t| t.payload_kind == PayloadKind::Slice)
        {
            topics.push(TopicRow {
                service: t.service.to_string(),
                note: "frames: not tapped here (sge hz)".into(),
                ..TopicRow::default()
            });
        }
        let order = |s: &str| TOPICS.iter().position(|t| t.service == s).unwrap_or(99);
        topics.sort_by_key(|t| order(&t.service));
        self.state.topics = topics;
        // Windows of 2 s for the rates.
        if self.window_start.elapsed() >= Duration::from_secs(2) {
            for t in &mut self.taps {
                let start = self.window_start_ns.max(t.opened_ns);
                t.rate.roll(t.stats.in_window(), start, now_ns);
                t.stats = RateStats::since(now_ns);
            }
            self.window_start = Instant::now();
            self.window_start_ns = now_ns;
        }
        self.refresh_processes();
        &self.state
    }

    fn refresh_processes(&mut self) {
        let cfg = self.obs.node().config().clone();
        let own = std::process::id();
        let nodes = sge_ipc::list_nodes(&cfg).unwrap_or_default();
        let hz = ticks_per_s();
        let mut rows = Vec::new();
        for n in nodes.into_iter().filter(|n| n.alive) {
            let Some(pid) = n.pid else { continue };
            if pid == own || n.name.is_empty() {
                continue;
            }
            let Some((ticks, rss_mb)) = proc_sample(pid) else {
                continue;
            };
            let now = Instant::now();
            let prev = self.cpu.get(&n.name).copied();
            let (cpu_pct, restarts) = match prev {
                Some((p, t, at, r)) if p == pid => {
                    let dt = now.duration_since(at).as_secs_f64();
                    let pct = if dt > 0.0 {
                        ticks.saturating_sub(t) as f64 / hz / dt * 100.0
                    } else {
                        0.0
                    };
                    (pct, r)
                }
                Some((_, _, _, r)) => (0.0, r + 1),
                None => (0.0, 0),
            };
            self.cpu.insert(n.name.clone(), (pid, ticks, now, restarts));
            rows.push(ProcessRow {
                name: n.name,
                pid,
                cpu_pct,
                rss_mb,
                restarts,
            });
        }
        rows.sort_by(|a, b| a.name.cmp(&b.name));
        self.state.processes = rows;
    }
}

fn learner_event(l: &mut LearnerView, e: &LearnerEvent) {
    l.events += 1;
    l.task_count = e.task_count;
    match e.kind() {
        Ok(LearnerEventKind::DriveValues) => {
            l.novelty = e.novelty;
            l.mastery = e.mastery;
        }
        Ok(LearnerEventKind::BehaviorSelected) => {
            if let Ok(b) = e.behavior() {
                l.behavior = b.name().to_string();
            }
            l.novelty = e.novelty;
            l.mastery = e.mastery;
        }
        Ok(LearnerEventKind::ActionCompleted) => l.last_action = e.action.as_str().to_string(),
        _ => {}
    }
}

/// Runs `sge top` (or, with `--snapshot`, prints one frame and returns it).
///
/// # Errors
/// [`WatchError`]; a terminal I/O error as [`WatchError::Usage`].
pub fn command(args: &TopArgs) -> Result<Option<String>, WatchError> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let mut c = Collector::new(args.prefix.as_deref())?;
    if let Some(s) = args.snapshot {
        if !(s > 0.0 && s.is_finite()) {
            return Err(WatchError::Usage(format!(
                "--snapshot must be a positive number, got {s}"
            )));
        }
        let end = Instant::now() + Duration::from_secs_f64(s);
        c.refresh();
        let mut next = Instant::now() + Duration::from_millis(500);
        while Instant::now() < end {
            c.drain();
            if Instant::now() >= next
                && end.saturating_duration_since(Instant::now()) > Duration::from_millis(300)
            {
                next += Duration::from_millis(500);
                c.refresh_processes();
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        c.drain();
        // Rates over the whole snapshot: no window reset before this frame.
        c.window_start = Instant::now();
        let state = c.refresh().clone();
        let height = state.processes.len() as u16 + state.topics.len() as u16 + 14;
        let mut term =
            ratatui::Terminal::new(ratatui::backend::TestBackend::new(args.width, height))
                .map_err(|e| WatchError::Usage(e.to_string()))?;
        term.draw(|f| render(f, &state))
            .map_err(|e| WatchError::Usage(e.to_string()))?;
        let text = screen_text(term.backend());
        print!("{text}");
        return Ok(Some(text));
    }
    interactive(&mut c).map_err(|e| WatchError::Usage(format!("terminal: {e}")))?;
    Ok(None)
}

/// The text of a test backend's screen, one line per row, trailing blanks cut.
pub fn screen_text(b: &ratatui::backend::TestBackend) -> String {
    let buf = b.buffer();
    let mut out = String::new();
    for y in 0..buf.area.height {
        let mut line = String::new();
        for x in 0..buf.area.width {
            line.push_str(buf[(x, y)].symbol());
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn interactive(c: &mut Collector) -> std::io::Result<()> {
    use ratatui::crossterm::event::{self, Event, KeyCode, KeyModifiers};
    let mut term = ratatui::try_init()?;
    let mut next = Instant::now();
    let result = (|| loop {
        c.drain();
        if Instant::now() >= next {
            next += Duration::from_millis(500);
            let state = c.refresh().clone();
            term.draw(|f| render(f, &state))?;
        }
        if event::poll(Duration::from_millis(2))? {
            if let Event::Key(k) = event::read()? {
                let ctrl_c =
                    k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                if ctrl_c || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                    return Ok(());
                }
            }
        }
    })();
    ratatui::restore();
    result
}

#[cfg(test)]
mod tests;
