//! The simulated teacher: styles, rates and timing, its box model and plan.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sge_hal::puzzle_box::{BoxSpec, BoxState, ChangedVars};
use sge_hal::speech::grammar::{Feedback, Grammar, GrammarBuildError, Utterance};
use sge_learner::CueKind;

use crate::{Seen, SessionTeacher};

/// The named teacher styles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TeacherStyle {
    /// The paper's averages (Tables 3 and 4).
    Paper,
    /// Only positive feedback (3 of the paper's 11 people).
    PositiveOnly,
    /// As much negative as positive feedback.
    Balanced,
    /// Names the goal before working toward it ("Leo, let's make it Blue", R9.3).
    PreLabeler,
    /// Names several aspects of a state at once ("it's open, and it's green", R9.3).
    MultiLabeler,
}

impl TeacherStyle {
    /// Every style.
    pub const ALL: [TeacherStyle; 5] = [
        TeacherStyle::Paper,
        TeacherStyle::PositiveOnly,
        TeacherStyle::Balanced,
        TeacherStyle::PreLabeler,
        TeacherStyle::MultiLabeler,
    ];

    /// The style's command-line name.
    pub fn name(self) -> &'static str {
        match self {
            TeacherStyle::Paper => "paper",
            TeacherStyle::PositiveOnly => "positive-only",
            TeacherStyle::Balanced => "balanced",
            TeacherStyle::PreLabeler => "pre-labeler",
            TeacherStyle::MultiLabeler => "multi-labeler",
        }
    }

    /// Every style's name, in the order of [`TeacherStyle::ALL`].
    pub fn names() -> [&'static str; 5] {
        Self::ALL.map(Self::name)
    }
}

impl std::fmt::Display for TeacherStyle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is none of the [`TeacherStyle`]s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown teacher style {0:?} (expected one of: paper, positive-only, balanced, pre-labeler, multi-labeler)")]
pub struct UnknownStyle(pub String);

impl std::str::FromStr for TeacherStyle {
    type Err = UnknownStyle;

    /// Parses a style's [name](TeacherStyle::name).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| UnknownStyle(s.to_owned()))
    }
}

/// Per robot action rates of each kind of scaffolding (Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    /// Action suggestions.
    pub suggestion: f64,
    /// Task labels.
    pub label: f64,
    /// Task tests.
    pub test: f64,
    /// Positive feedback.
    pub positive: f64,
    /// Negative feedback.
    pub negative: f64,
}

/// Context proportions of one kind of utterance (Table 4): after eye
/// contact, after an expression, during the action. Normalised when drawn.
pub type Contexts = [f64; 3];

/// Everything that makes a teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeacherConfig {
    /// The style's name (for logs).
    pub style: TeacherStyle,
    /// The goals taught, in order, as box labels.
    pub curriculum: Vec<String>,
    /// Rates per robot action (Table 3).
    pub rates: Rates,
    /// Contexts of suggestions, labels, tests, positive and negative feedback (Table 4).
    pub contexts: [Contexts; 5],
    /// Probability that a suggestion is a wrong (random other) action.
    pub wrong_suggestion_p: f64,
    /// Probability that a label comes one robot action late.
    pub late_label_p: f64,
    /// Name the goal before working toward it (R9.3 pre-labels).
    pub pre_label: bool,
    /// Name every label that holds, not only the one that changed (R9.3).
    pub multi_label: bool,
    /// Reaction time after eye contact or an expression (s, uniform range).
    pub reaction_s: (f64, f64),
    /// A goal counts as taught after this many successful tests of it.
    pub tests_to_move_on: u32,
    /// …or after this many robot actions spent on it.
    pub actions_per_goal: u32,
    /// Move on to the next goal as soon as the current one holds and has
    /// been named, without testing it first.
    pub move_on_when_named: bool,
    /// How long the teacher expects a robot action to last (s) until it has
    /// seen one end; from then on it uses the duration it saw. The
    /// experiment sets the learner's `action_seconds` here: one clock.
    pub action_seconds: f64,
}

impl TeacherConfig {
    /// The configuration of a named style teaching the first two of `goals`
    /// (the measured ones) in order, as an experiment's GUIDE condition does.
    pub fn teaching(style: TeacherStyle, goals: &[String]) -> Self {
        let mut cfg = Self::style(style);
        cfg.curriculum = goals.iter().take(2).cloned().collect();
        cfg
    }

    /// The configuration of a named style.
    pub fn style(style: TeacherStyle) -> Self {
        let paper = Self {
            style,
            curriculum: vec!["blue".into(), "open".into()],
            rates: Rates {
                suggestion: 0.85,
                label: 0.36,
                test: 0.17,
                positive: 0.31,
                negative: 0.11,
            },
            contexts: [
                [0.892, 0.084, 0.075],
                [0.879, 0.051, 0.136],
                [0.971, 0.049, 0.000],
                [0.469, 0.050, 0.582],
                [0.538, 0.000, 0.631],
            ],
            wrong_suggestion_p: 0.05,
            late_label_p: 0.05,
            pre_label: false,
            multi_label: false,
            reaction_s: (0.3, 1.0),
            tests_to_move_on: 2,
            actions_per_goal: 40,
            // §4.2: subjects were told they "can help Leo learn tasks by
            // making action suggestions, by naming aspects of the box, and
            // by testing that these named aspects have been learned": a goal
            // is tested before the next is taken up.
            move_on_when_named: false,
            action_seconds: sge_learner::LearnerConfig::default().action_seconds,
        };
        match style {
            TeacherStyle::Paper => paper,
            TeacherStyle::PositiveOnly => Self {
                rates: Rates {
                    positive: 0.42,
                    negative: 0.0,
                    ..paper.rates
                },
                ..paper
            },
            TeacherStyle::Balanced => Self {
                rates: Rates {
                    positive: 0.21,
                    negative: 0.21,
                    ..paper.rates
                },
                ..paper
            },
            TeacherStyle::PreLabeler => Self {
                pre_label: true,
                ..paper
            },
            TeacherStyle::MultiLabeler => Self {
                multi_label: true,
                ..paper
            },
        }
    }
}

/// Why a teacher could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TeacherNewError {
    /// A curriculum goal is not a label of the box.
    #[error("the box has no label {0:?} to teach")]
    UnknownGoal(String),
    /// The box's phrases do not make a grammar.
    #[error(transparent)]
    Grammar(#[from] GrammarBuildError),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Suggestion = 0,
    Label = 1,
    Test = 2,
    Positive = 3,
    Negative = 4,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Context {
    EyeContact = 0,
    Expression = 1,
    During = 2,
}

#[derive(Debug, Clone)]
struct Planned {
    kind: Kind,
    context: Context,
    /// Fixed time (during the action), or a delay after the context's cue.
    at: Option<f64>,
    delay: f64,
    text: String,
}

/// What the teacher saw of one robot action: the box before and after
/// (its own prediction), and what the action made hold.
struct ActionSeen<'a> {
    spec: &'a BoxSpec,
    /// When the action started (s).
    now: f64,
    /// How long an action lasts, as last seen (s).
    action_s: f64,
    /// The state before the action.
    s: BoxState,
    /// The state after it.
    s2: BoxState,
    /// The variables it changed.
    changed: ChangedVars,
    /// The curriculum's goals it reached (hold after, not before).
    reached: Vec<String>,
    /// The labels it made hold (hold after, not before).
    changed_labels: Vec<String>,
}

/// A teacher that plans on its own model of the box.
pub struct SimulatedTeacher {
    cfg: TeacherConfig,
    grammar: Grammar,
    rng: ChaCha8Rng,
    buckets: [f64; 5],
    state: Option<BoxState>,
    acting: Option<(usize, f64, BoxState)>,
    planned: Vec<Planned>,
    due: VecDeque<(f64, String)>,
    goal: usize,
    goal_actions: u32,
    goal_tests_passed: u32,
    labelled: Vec<String>,
    testing: Option<String>,
    late_label: Option<String>,
    pre_labelled: bool,
    /// Utterances made per kind.
    pub said: [u32; 5],
    /// Utterances made per kind and context (after eye contact, after an
    /// expression, during the action; Table 4).
    pub said_contexts: [[u32; 3]; 5],
    /// Times each curriculum goal was taken up (first time and returns).
    taken_up: Vec<u32>,
    /// The duration of the last robot action seen from start to end (s).
    seen_action_s: Option<f64>,
    /// Robot actions seen.
    pub actions_seen: u32,
}

impl SimulatedTeacher {
    /// A teacher for `spec` with its own seed.
    pub fn new(cfg: TeacherConfig, spec: &BoxSpec, seed: u64) -> Result<Self, TeacherNewError> {
        for g in &cfg.curriculum {
            if spec.label_holds(g, &spec.initial_state()).is_none() {
                return Err(TeacherNewError::UnknownGoal(g.clone()));
            }
        }
        Ok(Self {
            grammar: Grammar::from_box(spec, "Leo")?,
            rng: ChaCha8Rng::seed_from_u64(seed),
            buckets: [0.0; 5],
            state: None,
            acting: None,
            planned: Vec::new(),
            due: VecDeque::new(),
            goal: 0,
            goal_actions: 0,
            goal_tests_passed: 0,
            labelled: Vec::new(),
            testing: None,
            late_label: None,
            pre_labelled: false,
            said: [0; 5],
            said_contexts: [[0; 3]; 5],
            taken_up: {
                let mut v = vec![0; cfg.curriculum.len()];
                if let Some(first) = v.first_mut() {
                    *first = 1;
                }
                v
            },
            seen_action_s: None,
            actions_seen: 0,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TeacherConfig {
        &self.cfg
    }

    /// Per curriculum goal, the times the teacher took it up: the first
    /// time and every return to it (re-teaching).
    pub fn rounds(&self) -> Vec<(String, u32)> {
        self.cfg
            .curriculum
            .iter()
            .cloned()
            .zip(self.taken_up.iter().copied())
            .collect()
    }

    /// Moves to the next goal of the curriculum.
    fn next_goal(&mut self) {
        self.goal += 1;
        self.goal_actions = 0;
        self.goal_tests_passed = 0;
        self.pre_labelled = false;
        let n = self.taken_up.len();
        if n > 0 {
            self.taken_up[self.goal % n] += 1;
        }
    }

    /// The goal being taught now. Once every goal is taught the teacher goes
    /// round the curriculum again (the paper's teachers kept teaching and
    /// testing T_Blue and T_Open for the whole session).
    pub fn current_goal(&self) -> Option<&str> {
        let n = self.cfg.curriculum.len();
        (n > 0).then(|| self.cfg.curriculum[self.goal % n].as_str())
    }

    fn say(&self, u: &Utterance) -> Option<String> {
        self.grammar.render(u)
    }

    fn distance(&self, spec: &BoxSpec, s: &BoxState, goal: &str) -> Option<usize> {
        let path = spec
            .shortest_path(s, |sp, st| sp.label_holds(goal, st).unwrap_or(false), 12)
            .ok()??;
        Some(path.len())
    }

    fn draw_context(&mut self, kind: Kind) -> Context {
        let c = self.cfg.contexts[kind as usize];
        let total: f64 = c.iter().sum();
        let mut u = self.rng.gen::<f64>() * total;
        for (i, w) in c.iter().enumerate() {
            if u < *w {
                return [Context::EyeContact, Context::Expression, Context::During][i];
            }
            u -= w;
        }
        Context::EyeContact
    }

    /// Takes a token the bucket does not hold yet (down to −2): the next
    /// utterances of that kind wait until the debt is paid.
    fn borrow(&mut self, kind: Kind) -> bool {
        let b = &mut self.buckets[kind as usize];
        if *b > -1.0 {
            *b -= 1.0;
            true
        } else {
            false
        }
    }

    fn take(&mut self, kind: Kind) -> bool {
        if self.buckets[kind as usize] >= 1.0 {
            self.buckets[kind as usize] -= 1.0;
            true
        } else {
            false
        }
    }

    fn plan(&mut self, kind: Kind, start: f64, action_s: f64, text: String) {
        let context = self.draw_context(kind);
        let (lo, hi) = self.cfg.reaction_s;
        let delay = lo + (hi - lo) * self.rng.gen::<f64>();
        let at = (context == Context::During)
            .then(|| start + action_s * (0.2 + 0.6 * self.rng.gen::<f64>()));
        self.planned.push(Planned {
            kind,
            context,
            at,
            delay,
            text,
        });
    }

    /// Decides what to say about the action `a` from `s` (result `s2`, predicted).
    fn on_action(&mut self, spec: &BoxSpec, now: f64, a: usize, s: BoxState) {
        self.actions_seen += 1;
        self.goal_actions += 1;
        self.refill_buckets();
        let Ok((s2, changed)) = spec.step(&s, a) else {
            return;
        };
        let action_s = self.seen_action_s.unwrap_or(self.cfg.action_seconds);
        let goal = self.current_goal().map(str::to_owned);
        // Labels: a goal just reached first, else a labellable change.
        let reached: Vec<String> = self
            .cfg
            .curriculum
            .iter()
            .filter(|g| {
                spec.label_holds(g, &s2) == Some(true) && spec.label_holds(g, &s) != Some(true)
            })
            .cloned()
            .collect();
        let changed_labels: Vec<String> = spec
            .labels_holding(&s2)
            .into_iter()
            .filter(|l| spec.label_holds(l, &s) != Some(true))
            .map(str::to_owned)
            .collect();
        let seen = ActionSeen {
            spec,
            now,
            action_s,
            s,
            s2,
            changed,
            reached,
            changed_labels,
        };
        self.say_late_label(now, action_s);
        self.label_change(&seen);
        // Feedback: by progress toward the goal being taught.
        if let Some(g) = &goal {
            self.feedback(&seen, g);
        }
        self.move_on(spec, goal.is_some(), &s2);
        self.toward_goal(&seen);
    }

    /// Adds each kind's rate per robot action to its bucket (at most 2).
    fn refill_buckets(&mut self) {
        for (b, r) in self.buckets.iter_mut().zip([
            self.cfg.rates.suggestion,
            self.cfg.rates.label,
            self.cfg.rates.test,
            self.cfg.rates.positive,
            self.cfg.rates.negative,
        ]) {
            *b = (*b + r).min(2.0);
        }
    }

    /// Names the label held back from the last action (a late label).
    fn say_late_label(&mut self, now: f64, action_s: f64) {
        if let Some(l) = self.late_label.take() {
            if let Some(t) = self.say(&Utterance::TaskLabel {
                labels: vec![l.clone()],
            }) {
                self.plan(Kind::Label, now, action_s, t);
                self.labelled.push(l);
            }
        }
    }

    /// Names what the action made hold (a goal just reached first), now or,
    /// by chance, one action late.
    fn label_change(&mut self, seen: &ActionSeen<'_>) {
        let label_now = if !seen.reached.is_empty() {
            Some(seen.reached[0].clone())
        } else {
            seen.changed_labels.first().cloned()
        };
        let Some(l) = label_now else { return };
        let is_goal = seen.reached.contains(&l);
        // A goal just reached is always named; it is paid from the
        // same bucket (which may go into debt), so labels of every
        // kind together keep Table 3's rate and goal labels come first.
        if self.take(Kind::Label) || (is_goal && self.borrow(Kind::Label)) {
            if self.rng.gen::<f64>() < self.cfg.late_label_p {
                self.late_label = Some(l);
            } else {
                let labels = self.labels_to_name(seen, &l);
                if let Some(t) = self.say(&Utterance::TaskLabel {
                    labels: labels.clone(),
                }) {
                    self.plan(Kind::Label, seen.now, seen.action_s, t);
                    self.labelled.extend(labels);
                }
            }
        }
    }

    /// The labels one utterance names: `l`, and for a multi-labeler up to
    /// two more that changed too (else one more that holds).
    fn labels_to_name(&self, seen: &ActionSeen<'_>, l: &str) -> Vec<String> {
        let mut labels = vec![l.to_owned()];
        if self.cfg.multi_label {
            for other in seen.spec.labels_holding(&seen.s2) {
                if other != l && labels.len() < 3 && seen.changed_labels.iter().any(|c| c == other)
                {
                    labels.push(other.to_owned());
                }
            }
            if labels.len() == 1 {
                if let Some(other) = seen
                    .spec
                    .labels_holding(&seen.s2)
                    .into_iter()
                    .find(|o| *o != l)
                {
                    labels.push(other.to_owned());
                }
            }
        }
        labels
    }

    /// Positive or negative feedback by the progress the action made toward
    /// the goal `g`; a test that reached its goal counts toward moving on.
    fn feedback(&mut self, seen: &ActionSeen<'_>, g: &str) {
        let reached_g = seen.reached.iter().any(|r| r == g);
        let d1 = self.distance(seen.spec, &seen.s, g);
        let d2 = if reached_g {
            Some(0)
        } else {
            self.distance(seen.spec, &seen.s2, g)
        };
        let polarity = match (d1, d2) {
            (Some(d1), Some(d2)) if d2 < d1 => Some((Kind::Positive, Feedback::Positive)),
            (Some(d1), Some(d2))
                if d2 > d1 || (d2 == d1 && seen.changed.is_empty() && self.testing.is_some()) =>
            {
                Some((Kind::Negative, Feedback::Negative))
            }
            _ => None,
        };
        if let Some((kind, f)) = polarity {
            if self.take(kind) {
                if let Some(t) = self.say(&Utterance::Feedback(f)) {
                    self.plan(kind, seen.now, seen.action_s, t);
                }
            }
        }
        // A test that reached its goal counts toward moving on.
        if self.testing.as_deref() == Some(g) && reached_g {
            self.goal_tests_passed += 1;
            self.testing = None;
        }
    }

    /// Moves on to the next goal once the goal is taught (`had_goal`: there
    /// was one at the action's start), or once the goal holds in `s2` and
    /// has been named.
    fn move_on(&mut self, spec: &BoxSpec, had_goal: bool, s2: &BoxState) {
        // Move on once the goal is taught.
        if had_goal
            && (self.goal_tests_passed >= self.cfg.tests_to_move_on
                || self.goal_actions >= self.cfg.actions_per_goal)
        {
            self.next_goal();
        }
        // At a goal that has been named, work toward the next one.
        if let Some(g) = self.current_goal() {
            if self.cfg.move_on_when_named
                && spec.label_holds(g, s2) == Some(true)
                && self.labelled.iter().any(|l| l == g)
                && self.cfg.curriculum.len() > 1
            {
                self.next_goal();
            }
        }
    }

    /// Works toward the current goal: pre-labels it (R9.3), tests it once
    /// it has been labelled, or else suggests an action toward it.
    fn toward_goal(&mut self, seen: &ActionSeen<'_>) {
        let goal = self.current_goal().map(str::to_owned);
        let Some(g) = goal else { return };
        let at_goal = seen.spec.label_holds(&g, &seen.s2) == Some(true);
        // Pre-label (R9.3): name the goal before working toward it.
        if self.cfg.pre_label && !self.pre_labelled && !at_goal {
            if let Some(t) = self.say(&Utterance::PreLabel { label: g.clone() }) {
                self.plan(Kind::Label, seen.now, seen.action_s, t);
                self.pre_labelled = true;
            }
        }
        // Test a goal once it has been labelled, from a state where it is not true.
        if self.labelled.contains(&g) && !at_goal && self.take(Kind::Test) {
            if let Some(t) = self.say(&Utterance::TaskTest { label: g.clone() }) {
                self.plan(Kind::Test, seen.now, seen.action_s, t);
                self.testing = Some(g.clone());
                return;
            }
        }
        // Suggest the next action toward the goal (or, at the goal, leave it be).
        if self.take(Kind::Suggestion) {
            self.suggest(seen, &g, at_goal);
        }
    }

    /// Suggests a first action of a shortest path toward the goal `g` (or,
    /// at the goal, away from it), by chance a wrong one.
    fn suggest(&mut self, seen: &ActionSeen<'_>, g: &str, at_goal: bool) {
        let spec = seen.spec;
        // Toward the goal; when the goal already holds (the lid is still
        // open from last time), first undo it so that it can be taught
        // again. Any first action of a shortest path, chosen at random:
        // people differ in the route they take.
        let want = !at_goal;
        let dist = |st: &BoxState| -> Option<usize> {
            let path = spec
                .shortest_path(st, |sp, x| (sp.label_holds(g, x) == Some(true)) == want, 12)
                .ok()??;
            Some(path.len())
        };
        let d = dist(&seen.s2);
        let firsts: Vec<usize> = (0..spec.actions().len())
            .filter(|&a| {
                let Ok((n, _)) = spec.step(&seen.s2, a) else {
                    return false;
                };
                matches!((d, dist(&n)), (Some(d), Some(dn)) if dn + 1 == d)
            })
            .collect();
        let next = (!firsts.is_empty()).then(|| firsts[self.rng.gen_range(0..firsts.len())]);
        if let Some(next) = next {
            let n = spec.actions().len();
            let a = if self.rng.gen::<f64>() < self.cfg.wrong_suggestion_p && n > 1 {
                (next + 1 + self.rng.gen_range(0..n - 1)) % n
            } else {
                next
            };
            let name = spec.actions()[a].name.clone();
            if let Some(t) = self.say(&Utterance::ActionSuggestion { action: name }) {
                self.plan(Kind::Suggestion, seen.now, seen.action_s, t);
            }
        }
    }

    /// Releases the utterances planned for `context`; `seen_as` is the
    /// context they are actually said in (an expression context with no
    /// expression falls back to eye contact).
    fn release(&mut self, context: Context, seen_as: Context, now: f64) {
        let mut keep = Vec::new();
        for p in self.planned.drain(..) {
            if p.context == context && p.at.is_none() {
                self.due.push_back((now + p.delay, p.text));
                self.said[p.kind as usize] += 1;
                self.said_contexts[p.kind as usize][seen_as as usize] += 1;
            } else {
                keep.push(p);
            }
        }
        self.planned = keep;
    }
}

impl SessionTeacher for SimulatedTeacher {
    fn see(&mut self, now: f64, spec: &BoxSpec, seen: Seen<'_>) {
        match seen {
            Seen::ActionStarted { action } => {
                // Whatever was planned for the last action and not yet said is dropped:
                // the moment has passed.
                self.planned.clear();
                if let Some(s) = self.state {
                    self.acting = Some((action, now, s));
                    self.on_action(spec, now, action, s);
                    // During-action utterances go out at their own time.
                    let mut keep = Vec::new();
                    for p in self.planned.drain(..) {
                        match p.at {
                            Some(at) => {
                                self.due.push_back((at, p.text));
                                self.said[p.kind as usize] += 1;
                                self.said_contexts[p.kind as usize][Context::During as usize] += 1;
                            }
                            None => keep.push(p),
                        }
                    }
                    self.planned = keep;
                }
            }
            Seen::ActionEnded { after, .. } => {
                if let Some((_, start, _)) = self.acting {
                    self.seen_action_s = Some(now - start);
                }
                self.state = Some(after);
                self.acting = None;
            }
            Seen::Cue(c) => match c.kind {
                CueKind::EyeContact => self.release(Context::EyeContact, Context::EyeContact, now),
                k if k.is_expression() => {
                    self.release(Context::Expression, Context::Expression, now);
                }
                _ => {}
            },
        }
        // An expression context with no expression this time falls back to eye contact.
        if matches!(seen, Seen::Cue(c) if c.kind == CueKind::EyeContact) {
            self.release(Context::Expression, Context::EyeContact, now);
        }
    }

    fn speak(&mut self, now: f64, _spec: &BoxSpec, state: &BoxState, out: &mut Vec<String>) {
        if self.acting.is_none() {
            self.state = Some(*state);
        }
        let mut due: Vec<(f64, String)> = self.due.drain(..).collect();
        due.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (at, text) in due {
            if at <= now {
                out.push(text);
            } else {
                self.due.push_back((at, text));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_style_parses_from_its_name_and_displays_as_it() {
        for style in TeacherStyle::ALL {
            assert_eq!(style.name().parse::<TeacherStyle>(), Ok(style));
            assert_eq!(style.to_string(), style.name());
        }
        assert_eq!(TeacherStyle::names()[1], "positive-only");
        let goals = ["open".to_owned(), "blue".to_owned(), "song".to_owned()];
        let cfg = TeacherConfig::teaching(TeacherStyle::Balanced, &goals);
        assert_eq!(cfg.curriculum, ["open", "blue"]);
        assert_eq!(
            TeacherConfig {
                curriculum: vec!["blue".into(), "open".into()],
                ..cfg
            },
            TeacherConfig::style(TeacherStyle::Balanced)
        );
        assert_eq!(
            "shouty".parse::<TeacherStyle>(),
            Err(UnknownStyle("shouty".into()))
        );
    }
}
