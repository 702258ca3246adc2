//! Parsing: text → match keys → an [`Utterance`] or a [`ParseError`] (R9.1).

use super::words::{eq, excerpt, strip, strip_its, tokens};
use super::*;

enum Miss {
    NoMatch,
    TooManyLabels(usize),
}

impl Grammar {
    /// Parses one utterance's text. Never panics; every failure is a
    /// [`ParseError`] (R9.1).
    pub fn parse(&self, text: &str) -> Result<Utterance, ParseError> {
        let tokens = tokens(text);
        if tokens.is_empty() {
            return Err(ParseError::Empty);
        }
        let result = if tokens.len() > self.max_tokens {
            Err(Miss::NoMatch)
        } else {
            let t: Vec<&str> = tokens.iter().map(String::as_str).collect();
            self.parse_tokens(&t)
        };
        result.map_err(|miss| {
            let error = match miss {
                Miss::NoMatch => ParseError::DidNotParse {
                    text: excerpt(text),
                },
                Miss::TooManyLabels(count) => ParseError::TooManyLabels {
                    text: excerpt(text),
                    count,
                    max: MAX_LABELS,
                },
            };
            tracing::debug!(%error, "utterance not in grammar");
            error
        })
    }

    /// Parses raw bytes (e.g. a recognizer's output read from a pipe);
    /// invalid UTF-8 becomes U+FFFD, which separates words like punctuation,
    /// then the text is parsed as usual.
    pub fn parse_bytes(&self, bytes: &[u8]) -> Result<Utterance, ParseError> {
        self.parse(&String::from_utf8_lossy(bytes))
    }

    fn parse_tokens(&self, t: &[&str]) -> Result<Utterance, Miss> {
        let robot = &self.robot.keys;
        // Feedback.
        if strip(t, &["good"])
            .and_then(|r| strip(r, robot))
            .is_some_and(<[&str]>::is_empty)
        {
            return Ok(Utterance::Feedback(Feedback::Positive));
        }
        if POSITIVE.contains(&t) {
            return Ok(Utterance::Feedback(Feedback::Positive));
        }
        if NEGATIVE.contains(&t) {
            return Ok(Utterance::Feedback(Feedback::Negative));
        }
        // Task label: look [<robot>] <its> <label> ...
        if let Some(r) = strip(t, &["look"]) {
            let r = strip(r, robot).unwrap_or(r);
            return self
                .label_list(r)
                .map(|labels| Utterance::TaskLabel { labels });
        }
        let after_robot = strip(t, robot).unwrap_or(t);
        // Action suggestion and task test: [<robot>] try to ...
        if let Some(r) = strip(after_robot, &TRY_TO) {
            if let Some(goal) = strip(r, &MAKE_IT).and_then(|g| self.goal_exact(g)) {
                return Ok(Utterance::TaskTest { label: goal });
            }
            return self
                .actions
                .iter()
                .find(|e| eq(r, &e.phrase.keys))
                .map(|e| Utterance::ActionSuggestion {
                    action: e.action.clone(),
                })
                .ok_or(Miss::NoMatch);
        }
        // Query: [<robot>] is it <label>
        if let Some(r) = strip(after_robot, &IS_IT) {
            return self
                .label_exact(r)
                .map(|label| Utterance::Query { label })
                .ok_or(Miss::NoMatch);
        }
        // Pre-label: <robot> and "now", each at most once, in either order,
        // then let's make it <goal>.
        let mut r = t;
        let (mut had_robot, mut had_now) = (false, false);
        loop {
            if !had_robot {
                if let Some(x) = strip(r, robot) {
                    r = x;
                    had_robot = true;
                    continue;
                }
            }
            if !had_now {
                if let Some(x) = strip(r, &["now"]) {
                    r = x;
                    had_now = true;
                    continue;
                }
            }
            break;
        }
        if let Some(g) = strip(r, &LETS_MAKE_IT).or_else(|| strip(r, &LET_US_MAKE_IT)) {
            return self
                .goal_exact(g)
                .map(|label| Utterance::PreLabel { label })
                .ok_or(Miss::NoMatch);
        }
        Err(Miss::NoMatch)
    }

    /// `<its> <label> ( (and [<its>] | <its>) <label> )*`, at most
    /// [`MAX_LABELS`] labels.
    fn label_list(&self, r: &[&str]) -> Result<Vec<String>, Miss> {
        let mut r = strip_its(r).ok_or(Miss::NoMatch)?;
        let mut labels: Vec<String> = Vec::new();
        let mut count = 0;
        loop {
            let (label, rest) = self.label_prefix(r).ok_or(Miss::NoMatch)?;
            count += 1;
            if !labels.iter().any(|l| l == label) {
                labels.push(label.to_string());
            }
            r = rest;
            if r.is_empty() {
                break;
            }
            let mut separated = false;
            if let Some(x) = strip(r, &["and"]) {
                r = x;
                separated = true;
            }
            if let Some(x) = strip_its(r) {
                r = x;
                separated = true;
            }
            if !separated {
                return Err(Miss::NoMatch);
            }
        }
        if count > MAX_LABELS {
            return Err(Miss::TooManyLabels(count));
        }
        Ok(labels)
    }

    /// The label whose (it's-)phrase is the longest prefix of `r`.
    fn label_prefix<'a, 'b>(&self, r: &'a [&'b str]) -> Option<(&str, &'a [&'b str])> {
        self.labels
            .iter()
            .flat_map(|e| e.phrases.iter().map(move |p| (e, p)))
            .filter_map(|(e, p)| {
                strip(r, &p.keys).map(|rest| (e.label.as_str(), p.keys.len(), rest))
            })
            .max_by_key(|(_, len, _)| *len)
            .map(|(label, _, rest)| (label, rest))
    }

    fn label_exact(&self, r: &[&str]) -> Option<String> {
        self.labels
            .iter()
            .find(|e| e.phrases.iter().any(|p| eq(r, &p.keys)))
            .map(|e| e.label.clone())
    }

    fn goal_exact(&self, r: &[&str]) -> Option<String> {
        self.labels
            .iter()
            .find(|e| e.goals.iter().any(|p| eq(r, &p.keys)))
            .map(|e| e.label.clone())
    }
}
