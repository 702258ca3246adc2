//! A parsed utterance as its wire act: [`act_from`] (grammar parse →
//! `sge::ScaffoldAct`), [`utterance_from_text`] (text → the whole
//! `sge::Utterance` sample) and [`fixed_text`] (text cut to a fixed-size
//! wire string). Used by `sge-speech` and `sge speech recognize`.
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_hal::speech::grammar::Grammar;
//! use sge_hal::speech::utterance_from_text;
//! use sge_types::ScaffoldKind;
//!
//! let spec = BoxSpec::paper();
//! let grammar = Grammar::from_box(&spec, "Leo").unwrap();
//! let u = utterance_from_text(&grammar, &spec, "Leo, try to press the button", 7);
//! assert_eq!(u.act.kind(), Ok(ScaffoldKind::ActionSuggestion));
//! assert_eq!(u.act.action, "Button-Press");
//! assert_eq!(u.act.point_target, "button"); // the object the action is on
//! assert_eq!(u.spoken_at_ns, 7);
//!
//! let u = utterance_from_text(&grammar, &spec, "Leo, dance!", 8);
//! assert_eq!(u.act.kind(), Ok(ScaffoldKind::DidNotParse));
//! assert_eq!(u.text, "Leo, dance!");
//! ```

use sge_types::{FixedStr, ScaffoldAct, ScaffoldKind, Utterance};

use super::grammar::{Feedback, Grammar, Utterance as Parsed};
use crate::puzzle_box::BoxSpec;

/// `text` cut to at most `N` bytes at a character boundary, NULs removed;
/// `true` when it was cut.
pub fn fixed_text<const N: usize>(text: &str) -> (FixedStr<N>, bool) {
    let clean: std::borrow::Cow<'_, str> = if text.contains('\0') {
        text.replace('\0', "").into()
    } else {
        text.into()
    };
    let mut end = clean.len().min(N);
    while !clean.is_char_boundary(end) {
        end -= 1;
    }
    (
        FixedStr::new(&clean[..end]).unwrap_or_default(),
        end < clean.len(),
    )
}

fn push_label(act: &mut ScaffoldAct, label: &str) -> bool {
    match FixedStr::<16>::new(label) {
        Ok(l) => act.try_push_label(l).is_ok(),
        Err(_) => false,
    }
}

/// The wire act of a parsed utterance, or `None` when a name does not fit
/// its field (an action name over 32 bytes, a label over 16).
pub fn act_from(spec: &BoxSpec, parsed: &Parsed) -> Option<ScaffoldAct> {
    let one_label = |kind, label: &str| {
        let mut act = ScaffoldAct::new(kind);
        push_label(&mut act, label).then_some(act)
    };
    match parsed {
        Parsed::ActionSuggestion { action } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::ActionSuggestion);
            act.action = FixedStr::new(action).ok()?;
            if let Some(a) = spec.actions().iter().find(|a| &a.name == action) {
                act.point_target = FixedStr::new(&a.object).unwrap_or_default();
            }
            Some(act)
        }
        Parsed::TaskLabel { labels } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::TaskLabel);
            labels
                .iter()
                .all(|l| push_label(&mut act, l))
                .then_some(act)
        }
        Parsed::TaskTest { label } => one_label(ScaffoldKind::TaskTest, label),
        Parsed::PreLabel { label } => one_label(ScaffoldKind::PreLabel, label),
        Parsed::Query { label } => one_label(ScaffoldKind::Query, label),
        Parsed::Feedback(Feedback::Positive) => {
            Some(ScaffoldAct::new(ScaffoldKind::PositiveFeedback))
        }
        Parsed::Feedback(Feedback::Negative) => {
            Some(ScaffoldAct::new(ScaffoldKind::NegativeFeedback))
        }
        Parsed::Point { object } => {
            let mut act = ScaffoldAct::new(ScaffoldKind::Point);
            act.point_target = FixedStr::new(object).ok()?;
            Some(act)
        }
    }
}

/// Parses `text` and builds the utterance sample (confidence 1.0: typed or
/// simulated text). Anything that does not parse, or does not fit the wire
/// type, is a `DidNotParse` act with the text.
pub fn utterance_from_text(
    grammar: &Grammar,
    spec: &BoxSpec,
    text: &str,
    spoken_at_ns: u64,
) -> Utterance {
    let act = match grammar.parse(text) {
        Ok(parsed) => act_from(spec, &parsed).unwrap_or(ScaffoldAct::EMPTY),
        Err(_) => ScaffoldAct::EMPTY,
    };
    Utterance {
        spoken_at_ns,
        confidence: 1.0,
        act,
        text: fixed_text::<128>(text).0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let (f, cut) = fixed_text::<4>("abcdé");
        assert!(cut);
        assert_eq!(f, "abcd");
        let (f, cut) = fixed_text::<4>("abé");
        assert!(!cut);
        assert_eq!(f, "abé");
        let (f, cut) = fixed_text::<4>("abcé"); // 'é' does not fit whole
        assert!(cut);
        assert_eq!(f, "abc");
        assert_eq!(fixed_text::<8>("a\0b").0, "ab");
    }

    #[test]
    fn acts_that_do_not_fit_the_wire_are_refused() {
        let spec = BoxSpec::paper();
        let long = "x".repeat(40);
        assert!(act_from(
            &spec,
            &Parsed::ActionSuggestion {
                action: long.clone()
            }
        )
        .is_none());
        assert!(act_from(&spec, &Parsed::TaskTest { label: long }).is_none());
        let a = act_from(
            &spec,
            &Parsed::TaskLabel {
                labels: vec!["open".into(), "green".into()],
            },
        )
        .unwrap();
        assert_eq!(a.labels().len(), 2);
        let p = act_from(
            &spec,
            &Parsed::Point {
                object: "lid".into(),
            },
        )
        .unwrap();
        assert_eq!(p.kind(), Ok(ScaffoldKind::Point));
        assert_eq!(p.point_target, "lid");
    }
}
