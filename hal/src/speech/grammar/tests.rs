//! Tests of the R9 grammar: the paper's sentences, normalisation, errors,
//! extensions (R9.3), JSGF output, and property tests.

use proptest::prelude::*;

use super::*;

fn g() -> Grammar {
    Grammar::paper()
}

fn parse(text: &str) -> Result<Utterance, ParseError> {
    g().parse(text)
}

fn suggestion(action: &str) -> Utterance {
    Utterance::ActionSuggestion {
        action: action.into(),
    }
}

fn labels(ls: &[&str]) -> Utterance {
    Utterance::TaskLabel {
        labels: ls.iter().map(|l| l.to_string()).collect(),
    }
}

fn test_of(label: &str) -> Utterance {
    Utterance::TaskTest {
        label: label.into(),
    }
}

// --------------------------------------------------------- the paper's grammar

#[test]
fn paper_action_suggestions() {
    // R9: "Leo, try to [press the button | move the slider left | …]".
    for (text, action) in [
        ("Leo, try to press the button", "Button-Press"),
        ("Leo, try to move the slider left", "Slider-Left"),
        ("Leo, try to move the slider right", "Slider-Right"),
        ("Leo, try to move the switch left", "Switch-Left"),
        ("Leo, try to move the switch right", "Switch-Right"),
    ] {
        assert_eq!(parse(text), Ok(suggestion(action)), "{text}");
    }
}

#[test]
fn paper_task_labels() {
    // R9: "Look Leo, it's [Open | Closed | A Song | Blue | White | Green | Red | Yellow]".
    for (said, label) in [
        ("Open", "open"),
        ("Closed", "closed"),
        ("A Song", "song"),
        ("Blue", "blue"),
        ("White", "white"),
        ("Green", "green"),
        ("Red", "red"),
        ("Yellow", "yellow"),
    ] {
        for its in ["it's", "its", "it is"] {
            let text = format!("Look Leo, {its} {said}");
            assert_eq!(parse(&text), Ok(labels(&[label])), "{text}");
        }
    }
}

#[test]
fn paper_task_tests() {
    // R9: "Leo, try to make it [Open | Closed | Play a Song | Blue | …]".
    for (said, label) in [
        ("Open", "open"),
        ("Closed", "closed"),
        ("Play a Song", "song"),
        ("Blue", "blue"),
        ("White", "white"),
        ("Green", "green"),
        ("Red", "red"),
        ("Yellow", "yellow"),
    ] {
        let text = format!("Leo, try to make it {said}");
        assert_eq!(parse(&text), Ok(test_of(label)), "{text}");
    }
    // "a song" is the label phrase, "play a song" the goal phrase.
    assert!(parse("Leo, try to make it a song").is_err());
    assert!(parse("Look Leo, it's play a song").is_err());
}

#[test]
fn paper_feedback() {
    // R9: positive and negative feedback.
    for text in ["Good Leo", "Good job", "Well done"] {
        assert_eq!(
            parse(text),
            Ok(Utterance::Feedback(Feedback::Positive)),
            "{text}"
        );
    }
    for text in ["No", "Not quite"] {
        assert_eq!(
            parse(text),
            Ok(Utterance::Feedback(Feedback::Negative)),
            "{text}"
        );
    }
}

#[test]
fn every_sentence_parses_to_its_act() {
    let g = g();
    let sentences = g.sentences();
    // 5 actions + 8 labels + 8 tests + 5 feedback + 16 pre-labels + 8 queries
    // + 8·7 ordered label pairs in 2 forms.
    assert_eq!(sentences.len(), 5 + 8 + 8 + 5 + 16 + 8 + 56 * 2);
    for s in &sentences {
        assert_eq!(g.parse(&s.text).as_ref(), Ok(&s.utterance), "{}", s.text);
    }
    let texts: Vec<&str> = sentences.iter().map(|s| s.text.as_str()).collect();
    for expected in [
        "Leo, try to press the button",
        "Look Leo, it's a song",
        "Leo, try to make it play a song",
        "Good Leo",
        "Not quite",
        "Leo, let's make it blue",
        "Now let's make it blue",
        "Leo, is it open?",
        "Look Leo, it's open, and it's green",
        "Look Leo, it's open and green",
    ] {
        assert!(texts.contains(&expected), "missing {expected}");
    }
    let mut sorted = texts.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), texts.len(), "no sentence twice");
}

// -------------------------------------------------------------- normalisation

#[test]
fn case_punctuation_and_spacing_do_not_matter() {
    // R9: case-insensitive, punctuation ignored.
    for text in [
        "LEO, TRY TO PRESS THE BUTTON",
        "leo try to press the button",
        "  Leo ,try   to press\tthe button!!! ",
        "Leo... try to -- press the button?",
        "\"Leo\": try to (press) the [button].",
        "try to press the button",
        "Leo\ntry to press the button\n",
    ] {
        assert_eq!(parse(text), Ok(suggestion("Button-Press")), "{text:?}");
    }
    for text in [
        "look leo its blue",
        "Look, Leo! It\u{2019}s BLUE.",
        "LOOK LEO IT IS BLUE",
        "look it's blue",
        "Look Leo, it`s blue",
    ] {
        assert_eq!(parse(text), Ok(labels(&["blue"])), "{text:?}");
    }
    assert_eq!(
        parse("good LEO!"),
        Ok(Utterance::Feedback(Feedback::Positive))
    );
    assert_eq!(
        parse("well-done"),
        Ok(Utterance::Feedback(Feedback::Positive))
    );
    assert_eq!(parse("NO!!!"), Ok(Utterance::Feedback(Feedback::Negative)));
    assert_eq!(
        parse("not... quite"),
        Ok(Utterance::Feedback(Feedback::Negative))
    );
    assert_eq!(parse("leo try to make it PLAY A SONG"), Ok(test_of("song")));
}

// ------------------------------------------------------------------ extensions

#[test]
fn pre_labels() {
    // R9.3: "Leo, let's make it X" / "now let's make it X".
    let pre = |l: &str| Utterance::PreLabel { label: l.into() };
    assert_eq!(parse("Leo, let's make it Blue"), Ok(pre("blue")));
    assert_eq!(parse("now let's make it red"), Ok(pre("red")));
    assert_eq!(parse("Now, Leo, let's make it open"), Ok(pre("open")));
    assert_eq!(parse("Leo, now let's make it play a song"), Ok(pre("song")));
    assert_eq!(parse("let us make it closed"), Ok(pre("closed")));
    assert_eq!(parse("lets make it green"), Ok(pre("green")));
    assert!(parse("now now let's make it green").is_err());
    assert!(parse("Leo, let's make it purple").is_err());
}

#[test]
fn multiple_labels() {
    // R9.3: several labels for one state, up to MAX_LABELS.
    assert_eq!(
        parse("Look Leo, it's open, and it's green"),
        Ok(labels(&["open", "green"]))
    );
    assert_eq!(
        parse("Look Leo, it's open and green"),
        Ok(labels(&["open", "green"]))
    );
    assert_eq!(
        parse("look leo it's open, it's green"),
        Ok(labels(&["open", "green"]))
    );
    assert_eq!(
        parse("Look Leo, it's open and blue and it is a song, and it's closed"),
        Ok(labels(&["open", "blue", "song", "closed"]))
    );
    assert_eq!(parse("Look Leo, it's open and open"), Ok(labels(&["open"])));
    assert!(matches!(
        parse("Look Leo, it's open and blue and red and green and white"),
        Err(ParseError::TooManyLabels {
            count: 5,
            max: 4,
            ..
        })
    ));
    // Labels need a separator.
    assert!(matches!(
        parse("Look Leo, it's open green"),
        Err(ParseError::DidNotParse { .. })
    ));
    assert!(parse("Look Leo, it's open and").is_err());
}

#[test]
fn queries() {
    // R8 yes/no row.
    let q = |l: &str| Utterance::Query { label: l.into() };
    assert_eq!(parse("Leo, is it blue?"), Ok(q("blue")));
    assert_eq!(parse("is it a song"), Ok(q("song")));
    assert!(parse("Leo, is it purple?").is_err());
}

// ---------------------------------------------------------------------- errors

#[test]
fn out_of_grammar_is_did_not_parse() {
    // R9.1: a clear "did not parse", never silence.
    for text in [
        "Leo, dance",
        "try to press",
        "Look Leo it's purple",
        "Leo, try to press the button now",
        "Leo, try to",
        "look leo",
        "look leo it's",
        "good",
        "it's blue",
        "Leo",
        "good good leo",
        "Leo, try to make it",
        "yes",
        "leo, try to press the big red button",
    ] {
        match parse(text) {
            Err(ParseError::DidNotParse { text: t }) => assert_eq!(t, text),
            other => panic!("{text:?} gave {other:?}"),
        }
    }
    for text in ["", "   ", ",.;!?", "\t\n", "\u{1F600}\u{1F600}"] {
        assert_eq!(parse(text), Err(ParseError::Empty), "{text:?}");
    }
    let err = parse("Leo, dance").unwrap_err().to_string();
    assert!(
        err.contains("Leo, dance") && err.contains("try to press the button"),
        "{err}"
    );
}

#[test]
fn huge_and_garbage_inputs_are_clean_errors() {
    let huge = "la ".repeat(4000); // 12 kB
    match parse(&huge) {
        Err(ParseError::DidNotParse { text }) => {
            assert!(text.chars().count() <= MAX_ERROR_TEXT_CHARS + 1);
            assert!(text.ends_with('…'));
        }
        other => panic!("{other:?}"),
    }
    let long_valid_prefix = format!("Leo, try to press the button {}", "x".repeat(10_000));
    assert!(parse(&long_valid_prefix).is_err());
    let g = g();
    assert!(g.parse_bytes(&[0xff, 0xfe, 0x00, 0x80]).is_err());
    assert_eq!(
        g.parse_bytes(b"Good job"),
        Ok(Utterance::Feedback(Feedback::Positive))
    );
    // Invalid bytes become U+FFFD, which separates words like punctuation.
    assert_eq!(
        g.parse_bytes(b"Good \xff job"),
        Ok(Utterance::Feedback(Feedback::Positive))
    );
    assert!(g.parse_bytes(b"Go\xffod job").is_err());
    assert!(g.parse("\0\0\0").is_err());
}

// -------------------------------------------------------- building and render

#[test]
fn render_round_trips() {
    let g = g();
    for s in g.sentences() {
        let text = g.render(&s.utterance).unwrap();
        assert_eq!(g.parse(&text), Ok(s.utterance.clone()), "{text}");
    }
    let four = labels(&["open", "blue", "song", "red"]);
    let text = g.render(&four).unwrap();
    assert_eq!(
        text,
        "Look Leo, it's open, and it's blue, and it's a song, and it's red"
    );
    assert_eq!(g.parse(&text), Ok(four));
    assert_eq!(
        g.render(&Utterance::Point {
            object: "lid".into()
        }),
        None
    );
    assert_eq!(g.render(&test_of("purple")), None);
    assert_eq!(g.render(&suggestion("Dance")), None);
    assert_eq!(g.render(&labels(&[])), None);
    assert_eq!(g.render(&labels(&["red"; 5])), None);
}

#[test]
fn utterance_kinds_are_stable() {
    assert_eq!(suggestion("x").kind(), "action_suggestion");
    assert_eq!(
        Utterance::Point {
            object: "lid".into()
        }
        .kind(),
        "point"
    );
    assert_eq!(Utterance::Feedback(Feedback::Negative).kind(), "feedback");
}

#[test]
fn grammar_from_the_lever_box() {
    // R10.3: the grammar is data; another box brings its own words.
    let g = Grammar::from_box(&BoxSpec::lever(), "Leo").unwrap();
    assert_eq!(
        g.parse("Leo, try to pull the left lever"),
        Ok(suggestion("Pull-Left-Lever"))
    );
    assert_eq!(
        g.parse("Leo, try to make it ring the chime"),
        Ok(test_of("chime"))
    );
    assert_eq!(
        g.parse("Look Leo, it's a chime and teal"),
        Ok(labels(&["chime", "teal"]))
    );
    assert!(g.parse("Leo, try to press the button").is_err());
    assert_eq!(g.labels().count(), 6);
    assert_eq!(g.action_phrases().count(), 6);
}

#[test]
fn bad_grammar_data_is_rejected() {
    let act = |p: &str, a: &str| ActionPhrase {
        phrase: p.into(),
        action: a.into(),
    };
    use GrammarBuildError as E;
    assert_eq!(
        Grammar::new(" , ", [act("go", "Go")], []).unwrap_err(),
        E::EmptyRobotName
    );
    assert!(matches!(
        Grammar::new("Leo", [act("...", "Go")], []),
        Err(E::EmptyPhrase { .. })
    ));
    assert!(matches!(
        Grammar::new("Leo", [act("go", " ")], []),
        Err(E::EmptyActionName { .. })
    ));
    assert!(matches!(
        Grammar::new("Leo", [act("go", "A"), act("Go!", "B")], []),
        Err(E::DuplicatePhrase { kind: "action", .. })
    ));
    assert!(matches!(
        Grammar::new("Leo", [], [LabelPhrases::simple("Blue")]),
        Err(E::InvalidLabelName { .. })
    ));
    assert!(matches!(
        Grammar::new(
            "Leo",
            [],
            [LabelPhrases::simple("a"), LabelPhrases::simple("a")]
        ),
        Err(E::DuplicateLabel { .. })
    ));
    let mut two = LabelPhrases::simple("b");
    two.phrases = vec!["a".into()];
    assert!(matches!(
        Grammar::new("Leo", [], [LabelPhrases::simple("a"), two]),
        Err(E::DuplicatePhrase { kind: "label", .. })
    ));
    let mut none = LabelPhrases::simple("a");
    none.goal_phrases.clear();
    assert!(matches!(
        Grammar::new("Leo", [], [none]),
        Err(E::EmptyPhrase { .. })
    ));
    // An action phrase that collides with the task-test template.
    assert!(matches!(
        Grammar::new(
            "Leo",
            [act("make it blue", "Paint")],
            [LabelPhrases::simple("blue")]
        ),
        Err(E::Ambiguous { .. })
    ));
    // A label phrase that collides with the list separator.
    assert!(matches!(
        Grammar::new(
            "Leo",
            [act("go", "Go")],
            [
                LabelPhrases::simple("red"),
                {
                    let mut l = LabelPhrases::simple("rb");
                    l.phrases = vec!["red and blue".into()];
                    l
                },
                LabelPhrases::simple("blue")
            ]
        ),
        Err(E::Ambiguous { .. })
    ));
    // An empty grammar is fine, it just accepts only feedback.
    let g = Grammar::new("Leo", [], []).unwrap();
    assert_eq!(
        g.parse("good job"),
        Ok(Utterance::Feedback(Feedback::Positive))
    );
    assert!(g.to_jsgf().contains("<action> = <VOID>;"));
}

// ------------------------------------------------------------------------ JSGF

/// A small JSGF reader and matcher, enough to check that `to_jsgf` is
/// well-formed and describes the same language as the parser.
mod jsgf {
    use std::collections::HashMap;

    #[derive(Debug)]
    pub enum Exp {
        Alt(Vec<Exp>),
        Seq(Vec<Exp>),
        Opt(Box<Exp>),
        Rule(String),
        Word(String),
    }

    pub struct Jsgf {
        pub rules: HashMap<String, Exp>,
        pub public: Vec<String>,
    }

    #[derive(Debug, Clone, PartialEq)]
    enum Tok {
        Sym(char),
        Rule(String),
        Word(String),
    }

    fn lex(text: &str) -> Result<Vec<Tok>, String> {
        let mut out = Vec::new();
        let chars: Vec<char> = text.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c.is_whitespace() {
                i += 1;
            } else if "|[]()".contains(c) {
                out.push(Tok::Sym(c));
                i += 1;
            } else if c == '<' {
                let end = chars[i..]
                    .iter()
                    .position(|&x| x == '>')
                    .ok_or("unclosed <")?;
                let name: String = chars[i + 1..i + end].iter().collect();
                if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_') {
                    return Err(format!("bad rule name <{name}>"));
                }
                out.push(Tok::Rule(name));
                i += end + 1;
            } else {
                let start = i;
                while i < chars.len()
                    && !chars[i].is_whitespace()
                    && !"|[]()<>;=*+{}/\"".contains(chars[i])
                {
                    i += 1;
                }
                if i == start {
                    return Err(format!("unexpected {c:?}"));
                }
                let w: String = chars[start..i].iter().collect();
                if w.chars().any(|c| c.is_uppercase()) {
                    return Err(format!("word {w} is not lowercase"));
                }
                out.push(Tok::Word(w));
            }
        }
        Ok(out)
    }

    fn alt(t: &[Tok], i: &mut usize) -> Result<Exp, String> {
        let mut alts = vec![seq(t, i)?];
        while t.get(*i) == Some(&Tok::Sym('|')) {
            *i += 1;
            alts.push(seq(t, i)?);
        }
        Ok(Exp::Alt(alts))
    }

    fn seq(t: &[Tok], i: &mut usize) -> Result<Exp, String> {
        let mut items = Vec::new();
        loop {
            match t.get(*i) {
                None | Some(Tok::Sym('|' | ']' | ')')) => break,
                Some(Tok::Sym(open @ ('[' | '('))) => {
                    let close = if *open == '[' { ']' } else { ')' };
                    let optional = *open == '[';
                    *i += 1;
                    let inner = alt(t, i)?;
                    if t.get(*i) != Some(&Tok::Sym(close)) {
                        return Err(format!("expected {close}"));
                    }
                    *i += 1;
                    items.push(if optional {
                        Exp::Opt(Box::new(inner))
                    } else {
                        inner
                    });
                }
                Some(Tok::Rule(r)) => {
                    items.push(Exp::Rule(r.clone()));
                    *i += 1;
                }
                Some(Tok::Word(w)) => {
                    items.push(Exp::Word(w.clone()));
                    *i += 1;
                }
                Some(Tok::Sym(c)) => return Err(format!("unexpected {c}")),
            }
        }
        if items.is_empty() {
            return Err("empty alternative".into());
        }
        Ok(Exp::Seq(items))
    }

    pub fn read(text: &str) -> Result<Jsgf, String> {
        let body: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let mut statements = body.split(';').map(str::trim);
        if statements.next() != Some("#JSGF V1.0") {
            return Err("missing #JSGF V1.0 header".into());
        }
        if statements.next() != Some("grammar sge") {
            return Err("missing grammar name".into());
        }
        let mut rules = HashMap::new();
        let mut public = Vec::new();
        let rest: Vec<&str> = statements.collect();
        let Some((last, defs)) = rest.split_last() else {
            return Err("no rules".into());
        };
        if !last.is_empty() {
            return Err(format!("text after the last ';': {last}"));
        }
        for def in defs {
            let (head, exp) = def.split_once('=').ok_or(format!("no '=' in {def}"))?;
            let head = head.trim();
            let (is_public, name) = match head.strip_prefix("public") {
                Some(n) => (true, n.trim()),
                None => (false, head),
            };
            let name = name
                .strip_prefix('<')
                .and_then(|n| n.strip_suffix('>'))
                .ok_or(format!("bad rule head {head}"))?
                .to_string();
            let toks = lex(exp)?;
            let mut i = 0;
            let e = alt(&toks, &mut i)?;
            if i != toks.len() {
                return Err(format!("trailing tokens in <{name}>"));
            }
            if is_public {
                public.push(name.clone());
            }
            if rules.insert(name.clone(), e).is_some() {
                return Err(format!("<{name}> defined twice"));
            }
        }
        let g = Jsgf { rules, public };
        for e in g.rules.values() {
            g.check_refs(e)?;
        }
        Ok(g)
    }

    impl Jsgf {
        fn check_refs(&self, e: &Exp) -> Result<(), String> {
            match e {
                Exp::Alt(v) | Exp::Seq(v) => v.iter().try_for_each(|x| self.check_refs(x)),
                Exp::Opt(x) => self.check_refs(x),
                Exp::Rule(r) if r == "VOID" || r == "NULL" || self.rules.contains_key(r) => Ok(()),
                Exp::Rule(r) => Err(format!("<{r}> is used but not defined")),
                Exp::Word(_) => Ok(()),
            }
        }

        /// End positions after matching `e` from `start`. Words compare
        /// without apostrophes, as the parser does.
        fn ends(&self, e: &Exp, words: &[String], start: usize) -> Vec<usize> {
            let mut out: Vec<usize> = match e {
                Exp::Word(w) => match words.get(start) {
                    Some(x) if x.replace('\'', "") == w.replace('\'', "") => vec![start + 1],
                    _ => vec![],
                },
                Exp::Rule(r) if r == "VOID" => vec![],
                Exp::Rule(r) if r == "NULL" => vec![start],
                Exp::Rule(r) => self.ends(&self.rules[r], words, start),
                Exp::Opt(x) => {
                    let mut v = self.ends(x, words, start);
                    v.push(start);
                    v
                }
                Exp::Alt(v) => v.iter().flat_map(|x| self.ends(x, words, start)).collect(),
                Exp::Seq(v) => v.iter().fold(vec![start], |pos, x| {
                    pos.iter().flat_map(|&p| self.ends(x, words, p)).collect()
                }),
            };
            out.sort_unstable();
            out.dedup();
            out
        }

        pub fn accepts(&self, words: &[String]) -> bool {
            self.public
                .iter()
                .any(|r| self.ends(&self.rules[r], words, 0).contains(&words.len()))
        }
    }
}

fn jsgf_accepts(j: &jsgf::Jsgf, text: &str) -> bool {
    j.accepts(&words(text))
}

#[test]
fn jsgf_is_well_formed_and_contains_every_phrase() {
    let g = g();
    let text = g.to_jsgf();
    assert!(text.starts_with("#JSGF V1.0;\n"));
    assert!(text.contains("grammar sge;"));
    assert!(text.contains("public <utterance> = "));
    let spec = BoxSpec::paper();
    for a in spec.actions() {
        assert!(text.contains(&a.phrase.to_lowercase()), "{}", a.phrase);
    }
    for l in spec.labels() {
        for p in l.phrases.iter().chain(&l.goal_phrases) {
            assert!(text.contains(&p.to_lowercase()), "{p}");
        }
    }
    for w in [
        "leo",
        "good job",
        "well done",
        "not quite",
        "let's",
        "let us",
        "make it",
        "is it",
    ] {
        assert!(text.contains(w), "{w}");
    }
    let j = jsgf::read(&text).unwrap();
    assert_eq!(j.public, ["utterance"]);
}

#[test]
fn jsgf_accepts_exactly_what_the_parser_accepts_on_examples() {
    let g = g();
    let j = jsgf::read(&g.to_jsgf()).unwrap();
    for s in g.sentences() {
        assert!(jsgf_accepts(&j, &s.text), "JSGF rejects {}", s.text);
    }
    for text in [
        "look leo it is open and blue and it's a song and it's closed",
        "try to press the button",
        "now leo let's make it red",
        "let us make it red",
    ] {
        assert!(g.parse(text).is_ok(), "{text}");
        assert!(jsgf_accepts(&j, text), "{text}");
    }
    for text in [
        "leo dance",
        "look leo it's open and blue and red and green and white",
        "look leo it's open green",
        "good",
    ] {
        assert!(g.parse(text).is_err(), "{text}");
        assert!(!jsgf_accepts(&j, text), "{text}");
    }
}

// ------------------------------------------------------------------ proptests

fn vocabulary() -> Vec<String> {
    let g = g();
    let mut v: Vec<String> = g.sentences().iter().flat_map(|s| words(&s.text)).collect();
    v.extend(["it", "is", "us", "let", "and", "purple", "now"].map(String::from));
    v.sort();
    v.dedup();
    v
}

proptest! {
    #[test]
    fn arbitrary_strings_never_panic(text in "\\PC{0,300}") {
        let _ = g().parse(&text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = g().parse_bytes(&bytes);
    }

    #[test]
    fn random_word_salads_agree_with_jsgf(picks in proptest::collection::vec(any::<prop::sample::Index>(), 0..12)) {
        let vocab = vocabulary();
        let text = picks.iter().map(|i| i.get(&vocab).as_str()).collect::<Vec<_>>().join(" ");
        let g = g();
        let j = jsgf::read(&g.to_jsgf()).unwrap();
        prop_assert_eq!(g.parse(&text).is_ok(), jsgf_accepts(&j, &text), "{}", text);
    }

    #[test]
    fn mutated_sentences_agree_with_jsgf_and_round_trip(
        sentence in any::<prop::sample::Index>(),
        edits in proptest::collection::vec((0u8..3, any::<prop::sample::Index>(), any::<prop::sample::Index>()), 0..3),
    ) {
        let g = g();
        let j = jsgf::read(&g.to_jsgf()).unwrap();
        let vocab = vocabulary();
        let sentences = g.sentences();
        let mut w = words(&sentence.get(&sentences).text);
        for (kind, pos, word) in edits {
            match kind {
                0 => { let p = pos.index(w.len() + 1); w.insert(p, word.get(&vocab).clone()); }
                1 if !w.is_empty() => { let p = pos.index(w.len()); w.remove(p); }
                _ if !w.is_empty() => { let p = pos.index(w.len()); w[p] = word.get(&vocab).clone(); }
                _ => {}
            }
        }
        let text = w.join(" ");
        let parsed = g.parse(&text);
        prop_assert_eq!(parsed.is_ok(), jsgf_accepts(&j, &text), "{}", text);
        if let Ok(u) = parsed {
            if let Some(again) = g.render(&u) {
                prop_assert_eq!(g.parse(&again), Ok(u));
            }
        }
    }
}
