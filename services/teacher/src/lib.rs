//! `sge-teacher`: the simulated teacher ([`SimulatedTeacher`]) as a process.
//!
//! It sees what a person in the room sees, through the graph's topics:
//!
//! - `sge/belief/state` → the visible box state, rebuilt by inverting the
//!   box objects' state percepts (`sge_step::glue::state_from_beliefs`): a belief showing
//!   `type = light, color = blue` means `light = blue`. Only the box file's
//!   percept specs are used, no names are hard-coded;
//! - `sge/motor/status` → `Executing` is [`Seen::ActionStarted`];
//!   `Completed` (or `Stopped`) is [`Seen::ActionEnded`] with the state
//!   before and after — "after" is read once the next belief update has
//!   arrived, or `--settle-ms` after the status, whichever comes first;
//! - `sge/face/cue` → [`Seen::Cue`] with the learner's
//!   [`TransparencyCue`] rebuilt from the wire cue.
//!
//! Every `--speak-period-ms` (33 ms) it calls `speak()` and publishes each
//! sentence as a `sge::TextLine` on `sge/speech/text`. Teacher time is
//! seconds since the process started (monotonic).
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_step::glue::state_from_beliefs;
//! use sge_types::{BeliefSnapshot, BeliefState, PerceptValue};
//!
//! let spec = BoxSpec::paper();
//! // A belief about the LED, as the core publishes it.
//! let mut beliefs = BeliefState::new(1);
//! let mut led = BeliefSnapshot::new(7);
//! for (name, value) in [("type", "light"), ("toy", "box"), ("color", "blue")] {
//!     led.try_push(PerceptValue::new(name, value)?)?;
//! }
//! beliefs.try_push(led)?;
//! let state = state_from_beliefs(&spec, &beliefs, &spec.initial_state());
//! assert_eq!(spec.value_of(&state, "light"), Some("blue"));
//! assert_eq!(spec.value_of(&state, "lid"), Some("closed")); // unseen: unchanged
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::time::Duration;

use sge_hal::puzzle_box::{BoxLoadError, BoxSpec, BoxState};
use sge_ipc::{topic, Publisher, SetupError, Stop, Subscriber, WaitLoop};
use sge_learner::{CueKind, TransparencyCue};
use sge_sim_teacher::{Seen, SessionTeacher};
use sge_sim_teacher::{SimulatedTeacher, TeacherConfig, TeacherNewError, TeacherStyle};
use sge_types::{
    BeliefState, FaceCue, FixedStr, MotorState, MotorStatus, TextLine, TransparencyCue as WireCue,
};

/// Command-line arguments of `sge-teacher`.
#[derive(Debug, Clone, clap::Parser)]
#[command(name = "sge-teacher", about = "The simulated teacher as a process")]
pub struct TeacherArgs {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Box file; default: the paper box.
    #[arg(long = "box", value_name = "FILE")]
    pub box_file: Option<PathBuf>,
    /// Teacher style.
    #[arg(long, default_value_t = TeacherStyle::Paper, value_parser = clap::builder::TypedValueParser::try_map(
        clap::builder::PossibleValuesParser::new(TeacherStyle::names()), |s| s.parse::<TeacherStyle>()))]
    pub style: TeacherStyle,
    /// Seed of the teacher's choices.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// How often `speak()` is called, ms.
    #[arg(long, default_value_t = 33)]
    pub speak_period_ms: u64,
    /// Longest wait for the box to show an action's result, ms.
    #[arg(long, default_value_t = 150)]
    pub settle_ms: u64,
    /// `source_id` stamped into every sample header.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
}

/// Why the teacher could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum TeacherError {
    /// The box file.
    #[error(transparent)]
    Box(#[from] BoxLoadError),
    /// The teacher.
    #[error("cannot build the simulated teacher: {0}")]
    Teacher(#[from] TeacherNewError),
    /// The prefix, the node, a port or the WaitSet.
    #[error(transparent)]
    Setup(#[from] SetupError),
}
sge_ipc::setup_error_conversions!(TeacherError);

/// The learner's cue kind of a wire cue (same meaning, same order).
pub fn cue_kind(cue: WireCue) -> CueKind {
    match cue {
        WireCue::LookAtObject => CueKind::LookAtObject,
        WireCue::GazeFollowHuman => CueKind::GazeFollowHuman,
        WireCue::LookToHuman => CueKind::LookToHuman,
        WireCue::GlanceToHuman => CueKind::GlanceToHuman,
        WireCue::EyeContact => CueKind::EyeContact,
        WireCue::Nod => CueKind::Nod,
        WireCue::Shake => CueKind::Shake,
        WireCue::NodHappy => CueKind::NodHappy,
        WireCue::Confusion => CueKind::Confusion,
        WireCue::Surprise => CueKind::Surprise,
        WireCue::Concentration => CueKind::Concentration,
        WireCue::Happy => CueKind::Happy,
        WireCue::Sad => CueKind::Sad,
        WireCue::Blink => CueKind::Blink,
        WireCue::GazeShift => CueKind::GazeShift,
        WireCue::BodyMotion => CueKind::BodyMotion,
    }
}

use sge_step::glue::state_from_beliefs;

/// The teacher's view of the world and the [`SimulatedTeacher`], without
/// IPC: feed it samples, call [`TeacherBridge::tick`].
pub struct TeacherBridge {
    spec: BoxSpec,
    teacher: SimulatedTeacher,
    state: BoxState,
    acting: Option<(u64, usize, BoxState)>,
    /// (command, action, before, deadline s, belief arrived since)
    ending: Option<(u64, usize, BoxState, f64, bool)>,
    settle_s: f64,
    sentences: u64,
}

impl TeacherBridge {
    /// A bridge for `spec` with `teacher`; "after" states are read at most
    /// `settle_s` seconds after the end of an action.
    pub fn new(spec: BoxSpec, teacher: SimulatedTeacher, settle_s: f64) -> Self {
        let state = spec.initial_state();
        Self {
            spec,
            teacher,
            state,
            acting: None,
            ending: None,
            settle_s,
            sentences: 0,
        }
    }

    /// The visible box state.
    pub fn state(&self) -> BoxState {
        self.state
    }

    /// Sentences said so far.
    pub fn sentences(&self) -> u64 {
        self.sentences
    }

    /// The teacher.
    pub fn teacher(&self) -> &SimulatedTeacher {
        &self.teacher
    }

    /// A belief snapshot arrived.
    pub fn on_beliefs(&mut self, beliefs: &BeliefState) {
        self.state = state_from_beliefs(&self.spec, beliefs, &self.state);
        if let Some(e) = &mut self.ending {
            e.4 = true;
        }
    }

    /// A motor status arrived at teacher time `now` (s).
    pub fn on_status(&mut self, s: &MotorStatus, now: f64) {
        let Ok(state) = s.state() else { return };
        let name = s.action.try_as_str().unwrap_or("");
        match state {
            MotorState::Executing => {
                let Some(action) = self.spec.action_index(name) else {
                    tracing::warn!(
                        action = name,
                        "the robot executes an action the box does not have"
                    );
                    return;
                };
                self.finish_ending(now);
                self.acting = Some((s.command_seq, action, self.state));
                self.teacher
                    .see(now, &self.spec, Seen::ActionStarted { action });
            }
            MotorState::Completed | MotorState::Stopped => {
                if let Some((seq, action, before)) = self.acting.take() {
                    if seq == s.command_seq {
                        self.ending = Some((seq, action, before, now + self.settle_s, false));
                    } else {
                        self.acting = Some((seq, action, before));
                    }
                }
            }
            MotorState::Accepted | MotorState::Rejected => {}
        }
    }

    fn finish_ending(&mut self, now: f64) {
        if let Some((_, action, before, _, _)) = self.ending.take() {
            self.teacher.see(
                now,
                &self.spec,
                Seen::ActionEnded {
                    action,
                    before,
                    after: self.state,
                },
            );
        }
    }

    /// A face cue arrived at teacher time `now` (s).
    pub fn on_cue(&mut self, c: &FaceCue, now: f64) {
        let Ok(kind) = c.cue() else { return };
        // An action's end is seen before the cue that follows it.
        self.finish_ending(now);
        let target = c.target_object.try_as_str().ok().filter(|t| !t.is_empty());
        let cue = TransparencyCue {
            kind: cue_kind(kind),
            target: target.map(str::to_owned),
            at: now,
            duration_s: f64::from(c.duration_ms) / 1000.0,
        };
        self.teacher.see(now, &self.spec, Seen::Cue(&cue));
    }

    /// At teacher time `now`: ends a settled action, then lets the teacher
    /// speak; appends the sentences to `out`.
    pub fn tick(&mut self, now: f64, out: &mut Vec<String>) {
        if let Some((_, _, _, deadline, belief)) = self.ending {
            if belief || now >= deadline {
                self.finish_ending(now);
            }
        }
        let before = out.len();
        self.teacher.speak(now, &self.spec, &self.state, out);
        self.sentences += (out.len() - before) as u64;
    }
}

/// Runs `sge-teacher` until SIGINT/SIGTERM or `stop`; returns the number
/// of sentences said.
///
/// # Errors
/// [`TeacherError`].
pub fn run(args: &TeacherArgs, stop: &Stop) -> Result<u64, TeacherError> {
    let spec = match &args.box_file {
        Some(p) => BoxSpec::load(p)?,
        None => BoxSpec::paper(),
    };
    let teacher = SimulatedTeacher::new(TeacherConfig::style(args.style), &spec, args.seed)?;
    let mut bridge = TeacherBridge::new(spec, teacher, args.settle_ms as f64 / 1000.0);
    let (prefix, node) = sge_ipc::open_node("sge-teacher", args.prefix.as_deref())?;
    let beliefs = Subscriber::create(&node, &topic::BELIEF_STATE)?;
    let status = Subscriber::create(&node, &topic::MOTOR_STATUS)?;
    let cues = Subscriber::create(&node, &topic::FACE_CUE)?;
    let mut text: Publisher<TextLine> =
        Publisher::create(&node, &topic::SPEECH_TEXT, args.source_id)?;
    tracing::info!(prefix = %prefix, style = args.style.name(), seed = args.seed, "teacher ready");
    let t0 = sge_ipc::now_ns();
    let secs = || (sge_ipc::now_ns().saturating_sub(t0)) as f64 / 1e9;
    let mut out = Vec::new();
    // Woken by a sample or by the speak tick; either way everything is
    // drained and the teacher gets to speak.
    WaitLoop::new()
        .listeners([beliefs.listener(), status.listener(), cues.listener()])
        .interval(Duration::from_millis(args.speak_period_ms.max(1)))
        .timeout(Duration::from_millis(100))
        .run(stop, |_| {
            // Beliefs first: a status is judged against the freshest state.
            let _ = beliefs.drain(|_, b| bridge.on_beliefs(b));
            let now = secs();
            let _ = status.drain(|_, s| bridge.on_status(s, now));
            let _ = cues.drain(|_, c| bridge.on_cue(c, now));
            out.clear();
            bridge.tick(secs(), &mut out);
            for sentence in &out {
                let at = sge_ipc::now_ns();
                let (fixed, _) = fixed_text(sentence);
                match text.send_copy(TextLine::new(fixed, at), at) {
                    Ok(_) => tracing::info!(sentence = %sentence, "teacher says"),
                    Err(e) => {
                        tracing::warn!(error = %e, sentence = %sentence, "cannot publish a sentence")
                    }
                }
            }
        })?;
    tracing::info!(sentences = bridge.sentences(), "teacher stopped");
    Ok(bridge.sentences())
}

fn fixed_text(text: &str) -> (FixedStr<128>, bool) {
    let mut end = text.len().min(128);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    (
        FixedStr::new(&text[..end].replace('\0', "")).unwrap_or_default(),
        end < text.len(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::{BeliefSnapshot, PerceptValue};

    fn belief(id: u32, percepts: &[(&str, &str)]) -> BeliefSnapshot {
        let mut b = BeliefSnapshot::new(id);
        for (n, v) in percepts {
            b.try_push(PerceptValue::new(n, v).unwrap()).unwrap();
        }
        b
    }

    fn beliefs(list: &[BeliefSnapshot]) -> BeliefState {
        let mut s = BeliefState::new(1);
        for b in list {
            s.try_push(*b).unwrap();
        }
        s
    }

    #[test]
    fn state_is_rebuilt_from_state_percepts_of_any_box() {
        let spec = BoxSpec::paper();
        let s = beliefs(&[
            belief(1, &[("type", "light"), ("color", "green")]),
            belief(
                2,
                &[
                    ("type", "lid"),
                    ("state", "open"),
                    ("location", "0,150,100"),
                ],
            ),
            belief(3, &[("type", "switch"), ("position", "left")]),
            belief(4, &[("color", "purple")]), // not a value: ignored
            belief(5, &[("type", "slider"), ("toy", "box")]), // no state percept
        ]);
        let st = state_from_beliefs(&spec, &s, &spec.initial_state());
        let m = spec.state_to_map(&st);
        assert_eq!(m["light"], "green");
        assert_eq!(m["lid"], "open");
        assert_eq!(m["switch"], "left");
        assert_eq!(m["slider"], "right");
        // Stale beliefs are not what the teacher sees.
        let mut stale = belief(6, &[("type", "light"), ("color", "red")]);
        stale.stale = 1;
        let st2 = state_from_beliefs(&spec, &beliefs(&[stale]), &st);
        assert_eq!(spec.value_of(&st2, "light"), Some("green"));

        // The lever box: two levers share the state percept `pose`; the
        // constant `side` tells them apart, without it the belief is ambiguous.
        let lever = BoxSpec::lever();
        let s = beliefs(&[
            belief(1, &[("kind", "lever"), ("side", "right"), ("pose", "up")]),
            belief(2, &[("pose", "up")]),
        ]);
        let st = state_from_beliefs(&lever, &s, &lever.initial_state());
        assert_eq!(lever.value_of(&st, "right_lever"), Some("up"));
        assert_eq!(lever.value_of(&st, "left_lever"), Some("down"));
    }

    #[test]
    fn every_wire_cue_maps_to_the_learner_cue_of_the_same_name() {
        for (wire, learner) in WireCue::ALL.iter().zip(CueKind::ALL) {
            assert_eq!(cue_kind(*wire), learner);
            assert_eq!(format!("{wire:?}"), format!("{learner:?}"));
        }
    }

    fn status(seq: u64, action: &str, state: MotorState) -> MotorStatus {
        MotorStatus {
            command_seq: seq,
            state: state.into(),
            action: FixedStr::new(action).unwrap(),
            ..MotorStatus::EMPTY
        }
    }

    #[test]
    fn the_teacher_speaks_about_what_it_sees() {
        let spec = BoxSpec::paper();
        let teacher =
            SimulatedTeacher::new(TeacherConfig::style(TeacherStyle::Paper), &spec, 3).unwrap();
        let mut bridge = TeacherBridge::new(spec.clone(), teacher, 0.15);
        let mut out = Vec::new();
        let mut t = 0.0;
        let eye = FaceCue::new(WireCue::EyeContact, FixedStr::EMPTY, 0, 0);
        // Twenty button presses, each seen start to end, then eye contact.
        for seq in 1..=20u64 {
            bridge.tick(t, &mut out);
            bridge.on_status(&status(seq, "Button-Press", MotorState::Executing), t);
            t += 3.0;
            bridge.on_status(&status(seq, "Button-Press", MotorState::Completed), t);
            let (after, _) = spec.step(&bridge.state(), 0).unwrap();
            let colour = spec.value_at(&after, 2).unwrap().to_string();
            bridge.on_beliefs(&beliefs(&[belief(
                1,
                &[("type", "light"), ("color", &colour)],
            )]));
            bridge.tick(t, &mut out);
            assert_eq!(bridge.state(), after);
            bridge.on_cue(&eye, t);
            for _ in 0..40 {
                t += 0.033;
                bridge.tick(t, &mut out);
            }
        }
        assert_eq!(bridge.teacher().actions_seen, 20);
        assert!(!out.is_empty(), "the teacher said nothing in 20 actions");
        let grammar = sge_hal::speech::grammar::Grammar::paper();
        for s in &out {
            assert!(grammar.parse(s).is_ok(), "{s:?} is not in the grammar");
        }
        assert_eq!(bridge.sentences(), out.len() as u64);
    }
}
