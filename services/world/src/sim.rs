//! The world's logic without IPC: the box, actuation timing, and what the
//! sensors see (Vicon bodies, the LED colour, the sound level).
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_types::{FixedStr, MotorCommand, MotorState};
//! use sge_world::sim::{CommandOutcome, World};
//!
//! let mut world = World::new(BoxSpec::paper(), 0.0, 1);
//! let cmd = MotorCommand {
//!     command_seq: 1,
//!     duration_ns: 3_000_000_000,
//!     action: FixedStr::new("Button-Press").unwrap(),
//!     ..MotorCommand::EMPTY
//! };
//! // Accepted now, applied after its duration.
//! assert!(matches!(world.on_command(&cmd, 1_000), CommandOutcome::Scheduled { due_ns: 3_000_001_000 }));
//! assert!(world.poll(2_000_000_000).is_none());
//! let done = world.poll(3_000_001_000).unwrap();
//! assert_eq!(done.state(), Ok(MotorState::Completed));
//! assert_eq!(world.puzzle().value("light"), Some("red"));
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sge_hal::camera::LedColour;
use sge_hal::manipulator::SIM_STOP_ACTION;
use sge_hal::puzzle_box::{BoxSpec, PerceptSource, PuzzleBox};
use sge_hal::vicon::{ViconObject, ViconPacket};
use sge_types::{MotorCommand, MotorState, MotorStatus, RejectReason};

use crate::poses::{body_models, body_pose, BodyModel};

/// **\[decision\]** The longest action the world simulates; longer
/// `duration_ns` are clamped to it (with a warning).
pub const MAX_ACTION_NS: u64 = 60_000_000_000;

/// Sound level while a sound variable is active, dB.
pub const PLAYING_DB: f32 = -20.0;
/// Sound level in silence, dB.
pub const SILENT_DB: f32 = -90.0;

/// What became of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandOutcome {
    /// Accepted; it completes at `due_ns`.
    Scheduled {
        /// When the action is applied and `Completed` is reported.
        due_ns: u64,
    },
    /// Refused (or, for a stop request, stopped) at once; the status to
    /// publish.
    Rejected(MotorStatus),
}

/// Counters of the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WorldCounters {
    /// Actions applied.
    pub actions: u64,
    /// Commands rejected (unknown action, busy, bad name).
    pub rejected: u64,
    /// Actions that failed in the box (rule loop).
    pub failed: u64,
    /// Actions stopped before they were applied.
    pub stopped: u64,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    cmd: MotorCommand,
    action: usize,
    started_ns: u64,
    due_ns: u64,
}

/// The simulated box and robot arm.
#[derive(Debug)]
pub struct World {
    puzzle: PuzzleBox,
    bodies: Vec<BodyModel>,
    led_variable: Option<usize>,
    pending: Option<Pending>,
    rng: ChaCha8Rng,
    noise_mm: f64,
    counters: WorldCounters,
}

fn status(cmd: &MotorCommand, state: MotorState, reason: RejectReason) -> MotorStatus {
    MotorStatus {
        command_seq: cmd.command_seq,
        state: state.into(),
        reject_reason: reason.into(),
        action: cmd.action,
        ..MotorStatus::EMPTY
    }
}

impl World {
    /// A world with the box `spec` in its initial state; Vicon positions get
    /// uniform jitter of ±`noise_mm` per axis (0 = exact), drawn from `seed`.
    pub fn new(spec: BoxSpec, noise_mm: f64, seed: u64) -> Self {
        let bodies = body_models(&spec);
        // The LED: the first state percept whose variable's values are all
        // LED colour names.
        let led_variable = spec.objects().iter().find_map(|o| {
            o.percepts.iter().find_map(|p| match p.source {
                PerceptSource::Variable(v)
                    if spec.variables()[v]
                        .values
                        .iter()
                        .all(|x| LedColour::from_name(x).is_some()) =>
                {
                    Some(v)
                }
                _ => None,
            })
        });
        Self {
            puzzle: PuzzleBox::new(spec),
            bodies,
            led_variable,
            pending: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise_mm: if noise_mm.is_finite() {
                noise_mm.abs()
            } else {
                0.0
            },
            counters: WorldCounters::default(),
        }
    }

    /// The box.
    pub fn puzzle(&self) -> &PuzzleBox {
        &self.puzzle
    }

    /// The tracked bodies.
    pub fn bodies(&self) -> &[BodyModel] {
        &self.bodies
    }

    /// The counters.
    pub fn counters(&self) -> WorldCounters {
        self.counters
    }

    /// When the executing action completes, if one is executing.
    pub fn due_ns(&self) -> Option<u64> {
        self.pending.map(|p| p.due_ns)
    }

    /// A command arrives at `now_ns`. Unknown actions and commands arriving
    /// while another executes are rejected at once.
    /// A stop request ([`SIM_STOP_ACTION`]) cancels the executing action with
    /// its `command_seq` (any, for 0) without applying it: `Stopped`.
    pub fn on_command(&mut self, cmd: &MotorCommand, now_ns: u64) -> CommandOutcome {
        let name = cmd.action.try_as_str().unwrap_or("");
        if name == SIM_STOP_ACTION {
            return self.stop(cmd, now_ns);
        }
        let Some(action) = self.puzzle.spec().action_index(name) else {
            self.counters.rejected += 1;
            tracing::warn!(action = %cmd.action, seq = cmd.command_seq, known = ?self.action_names(), "unknown action rejected");
            let mut s = status(cmd, MotorState::Rejected, RejectReason::UnknownAction);
            s.finished_at_ns = now_ns;
            return CommandOutcome::Rejected(s);
        };
        if let Some(p) = &self.pending {
            self.counters.rejected += 1;
            tracing::warn!(action = name, seq = cmd.command_seq, executing = %p.cmd.action, "busy: command rejected");
            let mut s = status(cmd, MotorState::Rejected, RejectReason::Busy);
            s.finished_at_ns = now_ns;
            return CommandOutcome::Rejected(s);
        }
        let mut duration = cmd.duration_ns;
        if duration > MAX_ACTION_NS {
            tracing::warn!(
                duration_ns = duration,
                max_ns = MAX_ACTION_NS,
                "action duration clamped"
            );
            duration = MAX_ACTION_NS;
        }
        let due_ns = now_ns.saturating_add(duration);
        tracing::debug!(
            action = name,
            seq = cmd.command_seq,
            due_ns,
            "action started"
        );
        self.pending = Some(Pending {
            cmd: *cmd,
            action,
            started_ns: now_ns,
            due_ns,
        });
        CommandOutcome::Scheduled { due_ns }
    }

    fn stop(&mut self, cmd: &MotorCommand, now_ns: u64) -> CommandOutcome {
        let target = self
            .pending
            .filter(|p| cmd.command_seq == 0 || p.cmd.command_seq == cmd.command_seq);
        let mut s = match target {
            Some(p) => {
                self.pending = None;
                self.counters.stopped += 1;
                tracing::info!(action = %p.cmd.action, seq = p.cmd.command_seq, "action stopped before it was applied");
                let mut s = status(&p.cmd, MotorState::Stopped, RejectReason::None);
                s.started_at_ns = p.started_ns;
                s
            }
            // Nothing of that number executes: the stop is done.
            None => status(cmd, MotorState::Stopped, RejectReason::None),
        };
        s.finished_at_ns = now_ns;
        CommandOutcome::Rejected(s)
    }

    /// The box state as text, one `variable=value` line per variable (what
    /// a restarted world resumes from, see [`World::restore_state_text`]).
    pub fn state_text(&self) -> String {
        let spec = self.puzzle.spec();
        let state = self.puzzle.state();
        let mut out = String::new();
        for (v, &i) in spec.variables().iter().zip(state.as_slice()) {
            let value = v.values.get(usize::from(i)).map_or("?", String::as_str);
            out.push_str(&format!("{}={value}\n", v.name));
        }
        out
    }

    /// Puts the box in the state of `text` ([`World::state_text`]'s format;
    /// variables not named keep their initial value).
    ///
    /// # Errors
    /// A message naming the bad line (unknown variable or value, no `=`);
    /// the box is left as it was.
    pub fn restore_state_text(&mut self, text: &str) -> Result<(), String> {
        let spec = self.puzzle.spec();
        let mut indices: Vec<u8> = spec.variables().iter().map(|v| v.initial).collect();
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
            let (name, value) = line
                .split_once('=')
                .ok_or_else(|| format!("line {line:?} is not variable=value"))?;
            let vi = spec
                .variable_index(name)
                .ok_or_else(|| format!("unknown variable {name:?}"))?;
            let var = &spec.variables()[vi];
            let k = var
                .values
                .iter()
                .position(|x| x == value)
                .ok_or_else(|| format!("variable {name:?} has no value {value:?}"))?;
            indices[vi] = u8::try_from(k).map_err(|_| format!("value index {k} out of range"))?;
        }
        let state =
            sge_hal::puzzle_box::BoxState::from_indices(&indices).map_err(|e| e.to_string())?;
        self.puzzle.set_state(&state).map_err(|e| e.to_string())
    }

    fn action_names(&self) -> Vec<&str> {
        self.puzzle
            .spec()
            .actions()
            .iter()
            .map(|a| a.name.as_str())
            .collect()
    }

    /// Completes the executing action if it is due at `now_ns`: applies it
    /// to the box, logs before/after, and returns the `Completed` status
    /// (`Stopped` if the box failed, a rule loop in the box file).
    pub fn poll(&mut self, now_ns: u64) -> Option<MotorStatus> {
        let p = self.pending?;
        if now_ns < p.due_ns {
            return None;
        }
        self.pending = None;
        let spec = self.puzzle.spec().clone();
        let before = spec.describe(&self.puzzle.state());
        match self.puzzle.apply_index(p.action) {
            Ok(outcome) => {
                self.counters.actions += 1;
                tracing::info!(
                    action = %p.cmd.action,
                    seq = p.cmd.command_seq,
                    before = %before,
                    after = %spec.describe(&outcome.after),
                    changed = ?spec.changed_names(outcome.changed),
                    "action applied"
                );
                let mut s = status(&p.cmd, MotorState::Completed, RejectReason::None);
                s.started_at_ns = p.started_ns;
                s.finished_at_ns = now_ns;
                Some(s)
            }
            Err(e) => {
                self.counters.failed += 1;
                tracing::error!(action = %p.cmd.action, error = %e, "the box failed to apply the action");
                let mut s = status(&p.cmd, MotorState::Stopped, RejectReason::None);
                s.started_at_ns = p.started_ns;
                s.finished_at_ns = now_ns;
                Some(s)
            }
        }
    }

    /// The Vicon packet of frame `frame_number`: every body's pose now.
    pub fn vicon_packet(&mut self, frame_number: u32) -> ViconPacket {
        let mut packet = ViconPacket::new(frame_number);
        let state = self.puzzle.state();
        let acting_on = self
            .pending
            .map(|p| self.puzzle.spec().actions()[p.action].object.clone());
        for body in &self.bodies {
            let pressed = acting_on.as_deref() == Some(body.name.as_str());
            let (mut t, r) = body_pose(self.puzzle.spec(), body, &state, pressed);
            if self.noise_mm > 0.0 {
                for x in &mut t {
                    *x += self.rng.gen_range(-self.noise_mm..=self.noise_mm);
                }
            }
            match ViconObject::new(&body.name, t, r) {
                Ok(o) => {
                    // At most 32 bodies are ever tracked; more are dropped
                    // with a warning at start-up (see `WorldService::new`).
                    let _ = packet.try_push(o);
                }
                Err(e) => {
                    tracing::debug!(body = %body.name, error = %e, "body not representable in Vicon")
                }
            }
        }
        packet
    }

    /// The LED's colour now (`None` when the box has no LED or its value is
    /// not a colour).
    pub fn light(&self) -> Option<LedColour> {
        let v = self.led_variable?;
        let state = self.puzzle.state();
        self.puzzle
            .spec()
            .value_at(&state, v)
            .and_then(LedColour::from_name)
    }

    /// `true` while a sound plays: a pulse variable (the paper's song) is
    /// away from its rest value.
    pub fn playing(&self) -> bool {
        let spec = self.puzzle.spec();
        let state = self.puzzle.state();
        spec.variables()
            .iter()
            .enumerate()
            .any(|(i, v)| v.pulse && state.get(i) != Some(v.initial))
    }

    /// The sound level now, dB.
    pub fn sound_db(&self) -> f32 {
        if self.playing() {
            PLAYING_DB
        } else {
            SILENT_DB
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sge_types::FixedStr;

    fn cmd(seq: u64, action: &str, duration_ns: u64) -> MotorCommand {
        MotorCommand {
            command_seq: seq,
            duration_ns,
            action: FixedStr::new(action).unwrap(),
            ..MotorCommand::EMPTY
        }
    }

    fn pose<'a>(p: &'a ViconPacket, name: &str) -> &'a ViconObject {
        p.objects().iter().find(|o| o.name() == name).unwrap()
    }

    #[test]
    fn a_restarted_world_resumes_the_box_as_it_was() {
        let mut w = World::new(BoxSpec::paper(), 0.0, 0);
        w.on_command(&cmd(1, "Button-Press", 0), 0);
        w.poll(0).unwrap();
        w.on_command(&cmd(2, "Switch-Left", 0), 1);
        w.poll(1).unwrap();
        let text = w.state_text();
        assert!(
            text.contains("light=red") && text.contains("switch=left"),
            "{text}"
        );
        let mut again = World::new(BoxSpec::paper(), 0.0, 0);
        again.restore_state_text(&text).unwrap();
        assert_eq!(again.puzzle().state(), w.puzzle().state());
        // A damaged file is refused and leaves the initial state.
        let mut bad = World::new(BoxSpec::paper(), 0.0, 0);
        let initial = bad.puzzle().state();
        for text in ["light=ultraviolet\n", "nosuchvariable=1\n", "light\n"] {
            assert!(bad.restore_state_text(text).is_err(), "{text}");
            assert_eq!(bad.puzzle().state(), initial);
        }
    }

    #[test]
    fn a_stop_cancels_the_executing_action_and_the_box_stays() {
        let mut w = World::new(BoxSpec::paper(), 0.0, 0);
        let before = w.puzzle().state();
        assert!(matches!(
            w.on_command(&cmd(5, "Button-Press", 1_000), 0),
            CommandOutcome::Scheduled { .. }
        ));
        let stop = cmd(5, sge_hal::manipulator::SIM_STOP_ACTION, 0);
        let CommandOutcome::Rejected(s) = w.on_command(&stop, 10) else {
            panic!("a stop is answered at once")
        };
        assert_eq!((s.command_seq, s.state()), (5, Ok(MotorState::Stopped)));
        assert!(w.poll(2_000).is_none(), "a stopped action was applied");
        assert_eq!(w.puzzle().state(), before);
        assert_eq!((w.counters().stopped, w.counters().actions), (1, 0));
        // A stop about another command leaves the executing one alone.
        w.on_command(&cmd(6, "Button-Press", 1_000), 3_000);
        w.on_command(&cmd(99, sge_hal::manipulator::SIM_STOP_ACTION, 0), 3_010);
        assert_eq!(w.poll(4_000).map(|s| s.command_seq), Some(6));
    }

    #[test]
    fn busy_and_unknown_commands_are_rejected_with_their_reason() {
        let mut w = World::new(BoxSpec::paper(), 0.0, 0);
        assert!(matches!(
            w.on_command(&cmd(1, "Button-Press", 100), 0),
            CommandOutcome::Scheduled { due_ns: 100 }
        ));
        let CommandOutcome::Rejected(s) = w.on_command(&cmd(2, "Slider-Left", 100), 50) else {
            panic!("not rejected")
        };
        assert_eq!(s.reject_reason(), Ok(RejectReason::Busy));
        assert_eq!(s.command_seq, 2);
        let CommandOutcome::Rejected(s) = w.on_command(&cmd(3, "Fly", 100), 60) else {
            panic!("not rejected")
        };
        assert_eq!(s.reject_reason(), Ok(RejectReason::UnknownAction));
        assert_eq!(w.counters().rejected, 2);
        // The button is pressed (z −10 mm) while its action executes.
        assert_eq!(pose(&w.vicon_packet(1), "button").translation_mm[2], 20.0);
        assert_eq!(w.poll(100).unwrap().state(), Ok(MotorState::Completed));
        assert_eq!(pose(&w.vicon_packet(2), "button").translation_mm[2], 30.0);
        assert_eq!(w.light(), Some(LedColour::Red));
    }

    #[test]
    fn the_song_plays_until_the_next_action() {
        // Open the lid, then cycle the light to blue: the song plays.
        let mut w = World::new(BoxSpec::paper(), 0.0, 0);
        let mut t = 0;
        for a in [
            "Slider-Left",
            "Switch-Left",
            "Button-Press",
            "Button-Press",
            "Button-Press",
            "Button-Press",
        ] {
            t += 10;
            w.on_command(&cmd(t, a, 0), t);
            w.poll(t).unwrap();
        }
        assert_eq!(w.light(), Some(LedColour::Blue));
        assert!(w.playing());
        assert_eq!(w.sound_db(), PLAYING_DB);
        assert_eq!(
            pose(&w.vicon_packet(1), "lid").euler_xyz_rad,
            [1.2, 0.0, 0.0]
        );
        w.on_command(&cmd(99, "Slider-Right", 0), t + 1);
        w.poll(t + 1).unwrap();
        assert!(!w.playing());
        assert_eq!(w.sound_db(), SILENT_DB);
        assert_eq!(w.counters().actions, 7);
    }

    #[test]
    fn jitter_stays_within_bounds_and_other_boxes_work() {
        let mut w = World::new(BoxSpec::paper(), 2.0, 5);
        for f in 0..50 {
            let p = w.vicon_packet(f);
            let x = pose(&p, "slider").translation_mm[0];
            assert!((28.0..=32.0).contains(&x), "{x}");
        }
        let lever = World::new(BoxSpec::lever(), 0.0, 0);
        let names: Vec<_> = lever.bodies().iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names.len(), 4, "{names:?}"); // dial, drawer, left-lever, right-lever
        assert!(names.contains(&"drawer") && !names.contains(&"chime"));
        assert_eq!(lever.light(), None); // the dial's colours are not LED colours
    }
}
