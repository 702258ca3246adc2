//! The log of rejected lines: rate-limited and truncated, so a flood of
//! garbage (stdin or `sge/speech/text`) cannot flood the log.

/// Characters of a rejected line (or its error) that go into the log.
pub const LOG_TEXT_MAX: usize = 120;

/// At most one log line per second; the lines not logged are counted and
/// reported (`suppressed = n`) with the next one.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RateLimit {
    next_ns: u64,
    suppressed: u64,
}

impl RateLimit {
    /// `Some(lines suppressed since the last log line)` if a line may be
    /// logged at `now_ns`, else `None` (and the line is counted).
    pub(crate) fn allow(&mut self, now_ns: u64) -> Option<u64> {
        if now_ns >= self.next_ns {
            self.next_ns = now_ns.saturating_add(1_000_000_000);
            Some(std::mem::take(&mut self.suppressed))
        } else {
            self.suppressed += 1;
            None
        }
    }
}

/// `s` cut to at most [`LOG_TEXT_MAX`] characters (with `…` when cut).
pub(crate) fn clip(s: &str) -> std::borrow::Cow<'_, str> {
    match s.char_indices().nth(LOG_TEXT_MAX) {
        None => std::borrow::Cow::Borrowed(s),
        Some((i, _)) => std::borrow::Cow::Owned(format!("{}…", &s[..i])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_per_second_and_the_rest_counted() {
        let mut r = RateLimit::default();
        assert_eq!(r.allow(5), Some(0));
        assert_eq!(r.allow(6), None);
        assert_eq!(r.allow(999_999_999), None);
        assert_eq!(r.allow(1_000_000_005), Some(2));
        assert_eq!(r.allow(1_000_000_006), None);
    }

    #[test]
    fn clip_keeps_120_characters() {
        assert_eq!(clip("short"), "short");
        let long = "é".repeat(300);
        let c = clip(&long);
        assert_eq!(c.chars().count(), LOG_TEXT_MAX + 1);
        assert!(c.ends_with('…'));
    }
}
