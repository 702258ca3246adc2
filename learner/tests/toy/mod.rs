//! A tiny world for the learner's behavior tests: a lamp toggled by `Toggle`,
//! a dial cycled 0 → 1 → 2 → 0 by `Turn`, and `Wave`, which changes nothing.
//! It is not the puzzle box: the learner must work on any world (R10.3).

#![allow(dead_code)]

use sge_learner::{
    ActionSpec, Decision, EventKind, Learner, LearnerConfig, LearnerEvent, PerceptReading,
};

#[derive(Default)]
pub struct Toy {
    pub lamp: bool,
    pub dial: u8,
}

impl Toy {
    pub fn new() -> Self {
        Self {
            lamp: false,
            dial: 0,
        }
    }

    pub fn actions() -> Vec<ActionSpec> {
        vec![
            ActionSpec::new("Toggle", Some("lamp")),
            ActionSpec::new("Turn", Some("dial")),
            ActionSpec::new("Wave", None),
        ]
    }

    pub fn apply(&mut self, a: usize) {
        match a {
            0 => self.lamp = !self.lamp,
            1 => self.dial = (self.dial + 1) % 3,
            _ => {}
        }
    }

    pub fn perceive(&self, leo: &mut Learner, now: f64) {
        let dial = ["0", "1", "2"][self.dial as usize];
        let lamp = if self.lamp { "on" } else { "off" };
        let r = |source, percept, value| PerceptReading {
            source,
            location_mm: None,
            percept,
            value,
            match_value: 1.0,
        };
        leo.perceive(
            now,
            &[
                r("lamp", "type", "lamp"),
                r("lamp", "state", lamp),
                r("dial", "type", "dial"),
                r("dial", "position", dial),
            ],
        );
    }
}

/// Drives `leo` in the toy world: perceive every tick of 1/30 s, execute
/// decisions for `action_seconds`. `hook` runs before each advance and may
/// speak to the learner. Returns the events.
pub struct Session {
    pub leo: Learner,
    pub world: Toy,
    pub now: f64,
    pub events: Vec<LearnerEvent>,
    pub decisions: Vec<Decision>,
}

impl Session {
    pub fn new(cfg: LearnerConfig, seed: u64) -> Self {
        let mut leo = Learner::new(cfg, Toy::actions(), seed).unwrap();
        let world = Toy::new();
        world.perceive(&mut leo, 0.0);
        Self {
            leo,
            world,
            now: 0.0,
            events: Vec::new(),
            decisions: Vec::new(),
        }
    }

    /// Runs until `n` more actions have completed.
    pub fn actions(&mut self, n: usize, mut before: impl FnMut(&mut Learner, f64, &mut Toy)) {
        let target = self.decisions.len() + n;
        let dt = self.leo.config().tick_s;
        let mut guard = 0;
        while self.decisions.len() < target {
            guard += 1;
            assert!(guard < 1_000_000, "no progress");
            self.world.perceive(&mut self.leo, self.now);
            before(&mut self.leo, self.now, &mut self.world);
            if let Some(d) = self.leo.advance(self.now) {
                self.step(d);
            }
            self.now += dt;
            self.events.extend(self.leo.drain_events());
        }
    }

    /// Executes one decision: the action takes `action_seconds`.
    pub fn step(&mut self, d: Decision) {
        let end = self.now + self.leo.config().action_seconds;
        let dt = self.leo.config().tick_s;
        while self.now + dt < end {
            self.now += dt;
            self.leo.advance(self.now);
        }
        self.now = end;
        self.world.apply(d.action);
        self.world.perceive(&mut self.leo, self.now);
        self.leo.action_completed(self.now);
        self.decisions.push(d);
        self.events.extend(self.leo.drain_events());
    }

    /// Hears a suggestion of `action` and runs until one more action completed.
    pub fn suggest(&mut self, action: &str) {
        self.leo.hear(
            self.now,
            sge_learner::Scaffold::SuggestAction {
                action: action.into(),
            },
        );
        self.actions(1, |_, _, _| {});
    }

    /// Hears `labels` and waits, suggesting the no-op `Wave`, until the
    /// Novelty behavior has attached every label (R7.4: a label raises
    /// Novelty's weight but does not force it).
    pub fn teach_label(&mut self, labels: &[&str]) {
        self.events.extend(self.leo.drain_events());
        let taken = |s: &Self| s.count(|k| matches!(k, EventKind::TaskLabelled { .. }));
        let before = taken(self);
        self.leo.hear(
            self.now,
            sge_learner::Scaffold::Label {
                labels: labels.iter().map(|l| l.to_string()).collect(),
            },
        );
        for _ in 0..30 {
            if taken(self) >= before + labels.len() {
                return;
            }
            self.leo.hear(
                self.now,
                sge_learner::Scaffold::SuggestAction {
                    action: "Wave".into(),
                },
            );
            self.actions(1, |_, _, _| {});
        }
        panic!("labels {labels:?} were never taken");
    }

    pub fn cues(&self) -> Vec<sge_learner::TransparencyCue> {
        self.events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Cue(c) => Some(c.clone()),
                _ => None,
            })
            .collect()
    }

    pub fn count(&self, f: impl Fn(&EventKind) -> bool) -> usize {
        self.events.iter().filter(|e| f(&e.kind)).count()
    }
}
