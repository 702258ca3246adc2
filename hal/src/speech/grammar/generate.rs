//! Generation: the grammar's canonical sentences, the text of an act, and the
//! grammar as JSGF for a recognizer.

use super::*;

impl Grammar {
    /// Every canonical sentence of the grammar with its act: each action
    /// phrase, label phrase and goal phrase in each template, the five
    /// feedback sentences, and every ordered pair of distinct labels in both
    /// multi-label forms. (Optional words, "it is" for "it's", and lists of 3–4
    /// labels are accepted by [`parse`](Self::parse) too but not enumerated.)
    pub fn sentences(&self) -> Vec<Sentence> {
        let robot = &self.robot.text;
        let mut out = Vec::new();
        let mut add = |text: String, utterance: Utterance| out.push(Sentence { text, utterance });
        for e in &self.actions {
            add(
                format!("{robot}, try to {}", e.phrase.text),
                Utterance::ActionSuggestion {
                    action: e.action.clone(),
                },
            );
        }
        for e in &self.labels {
            for p in &e.phrases {
                add(
                    format!("Look {robot}, it's {}", p.text),
                    Utterance::TaskLabel {
                        labels: vec![e.label.clone()],
                    },
                );
            }
        }
        for e in &self.labels {
            for g in &e.goals {
                add(
                    format!("{robot}, try to make it {}", g.text),
                    Utterance::TaskTest {
                        label: e.label.clone(),
                    },
                );
            }
        }
        let positive = Utterance::Feedback(Feedback::Positive);
        let negative = Utterance::Feedback(Feedback::Negative);
        add(format!("Good {robot}"), positive.clone());
        add("Good job".into(), positive.clone());
        add("Well done".into(), positive);
        add("No".into(), negative.clone());
        add("Not quite".into(), negative);
        for e in &self.labels {
            for g in &e.goals {
                let u = Utterance::PreLabel {
                    label: e.label.clone(),
                };
                add(format!("{robot}, let's make it {}", g.text), u.clone());
                add(format!("Now let's make it {}", g.text), u);
            }
        }
        for e in &self.labels {
            for p in &e.phrases {
                add(
                    format!("{robot}, is it {}?", p.text),
                    Utterance::Query {
                        label: e.label.clone(),
                    },
                );
            }
        }
        for a in &self.labels {
            for b in &self.labels {
                if a.label == b.label {
                    continue;
                }
                let (Some(pa), Some(pb)) = (a.phrases.first(), b.phrases.first()) else {
                    continue;
                };
                let u = Utterance::TaskLabel {
                    labels: vec![a.label.clone(), b.label.clone()],
                };
                add(
                    format!("Look {robot}, it's {}, and it's {}", pa.text, pb.text),
                    u.clone(),
                );
                add(format!("Look {robot}, it's {} and {}", pa.text, pb.text), u);
            }
        }
        out
    }

    /// The canonical sentence for an act (what a simulated teacher says), or
    /// `None` when the act is not speech ([`Utterance::Point`]) or names an
    /// action or label this grammar does not have.
    pub fn render(&self, utterance: &Utterance) -> Option<String> {
        let robot = &self.robot.text;
        let label_phrase = |label: &str| {
            self.labels
                .iter()
                .find(|e| e.label == label)
                .and_then(|e| e.phrases.first())
                .map(|p| p.text.as_str())
        };
        let goal_phrase = |label: &str| {
            self.labels
                .iter()
                .find(|e| e.label == label)
                .and_then(|e| e.goals.first())
                .map(|p| p.text.as_str())
        };
        match utterance {
            Utterance::ActionSuggestion { action } => self
                .actions
                .iter()
                .find(|e| e.action == *action)
                .map(|e| format!("{robot}, try to {}", e.phrase.text)),
            Utterance::TaskLabel { labels } => {
                if labels.is_empty() || labels.len() > MAX_LABELS {
                    return None;
                }
                let phrases: Option<Vec<&str>> = labels.iter().map(|l| label_phrase(l)).collect();
                Some(format!(
                    "Look {robot}, it's {}",
                    phrases?.join(", and it's ")
                ))
            }
            Utterance::TaskTest { label } => {
                goal_phrase(label).map(|g| format!("{robot}, try to make it {g}"))
            }
            Utterance::PreLabel { label } => {
                goal_phrase(label).map(|g| format!("{robot}, let's make it {g}"))
            }
            Utterance::Query { label } => {
                label_phrase(label).map(|p| format!("{robot}, is it {p}?"))
            }
            Utterance::Feedback(Feedback::Positive) => Some(format!("Good {robot}")),
            Utterance::Feedback(Feedback::Negative) => Some("No".to_string()),
            Utterance::Point { .. } => None,
        }
    }

    /// The same language as a JSGF grammar (`#JSGF V1.0; grammar sge;
    /// public <utterance> = …;`), generated from this grammar's data, words
    /// lowercase, for constraining a speech recognizer (CMU Sphinx).
    pub fn to_jsgf(&self) -> String {
        fn alternatives<'a>(items: impl Iterator<Item = &'a Phrase>) -> String {
            let mut seen: Vec<String> = Vec::new();
            for p in items {
                let s = p.jsgf();
                if !seen.contains(&s) {
                    seen.push(s);
                }
            }
            if seen.is_empty() {
                "<VOID>".to_string()
            } else {
                seen.join(" | ")
            }
        }
        let actions = alternatives(self.actions.iter().map(|e| &e.phrase));
        let labels = alternatives(self.labels.iter().flat_map(|e| e.phrases.iter()));
        let goals = alternatives(self.labels.iter().flat_map(|e| e.goals.iter()));
        let robot = self.robot.jsgf();
        let mut more = String::new();
        for _ in 1..MAX_LABELS {
            more = if more.is_empty() {
                "[<more_label>]".to_string()
            } else {
                format!("[<more_label> {more}]")
            };
        }
        format!(
            "#JSGF V1.0;\n\
             \n\
             grammar sge;\n\
             \n\
             // Generated by sge_hal::speech::grammar::Grammar::to_jsgf (SGE-SPEC R9).\n\
             \n\
             public <utterance> = <action_suggestion> | <task_label> | <task_test> | <pre_label> | <query> | <feedback>;\n\
             \n\
             <robot> = {robot};\n\
             <its> = it's | its | it is;\n\
             <action> = {actions};\n\
             <label> = {labels};\n\
             <goal> = {goals};\n\
             <action_suggestion> = [<robot>] try to <action>;\n\
             <task_label> = look [<robot>] <its> <label> {more};\n\
             <more_label> = (and [<its>] | <its>) <label>;\n\
             <task_test> = [<robot>] try to make it <goal>;\n\
             <pre_label> = [<robot>] <lets> make it <goal> | [<robot>] now <lets> make it <goal> | now <robot> <lets> make it <goal>;\n\
             <lets> = let's | let us;\n\
             <query> = [<robot>] is it <label>;\n\
             <feedback> = good <robot> | good job | well done | no | not quite;\n"
        )
    }
}
