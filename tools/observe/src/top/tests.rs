//! Tests of `sge top`: the frame, the learner panel, the process figures, the rates.

use super::*;
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use sge_types::SampleHeader;

fn state() -> TopState {
    TopState {
        prefix: "sge_t_".into(),
        elapsed_s: 3.0,
        processes: vec![
            ProcessRow {
                name: "sge-core".into(),
                pid: 1234,
                cpu_pct: 12.5,
                rss_mb: 20.0,
                restarts: 2,
            },
            ProcessRow {
                name: "sge-vicon".into(),
                pid: 1235,
                cpu_pct: 1.0,
                rss_mb: 8.0,
                restarts: 0,
            },
        ],
        topics: vec![
            TopicRow {
                service: "sge/mocap/frame".into(),
                rate_hz: 99.9,
                pipeline_ms: 0.1,
                transport_us: 45.0,
                age_ms: 3.0,
                gaps: 1,
                total: 300,
                note: String::new(),
            },
            TopicRow {
                service: "sge/speech/text".into(),
                note: "not published (yet)".into(),
                ..TopicRow::default()
            },
        ],
        learner: LearnerView {
            novelty: 0.5,
            mastery: 0.5,
            behavior: "Mastery".into(),
            last_action: "Press-Button".into(),
            last_cue: "Concentration".into(),
            task_count: 3,
            events: 17,
        },
        notes: vec!["sge/face/cue: 1 samples with bad values".into()],
    }
}

#[test]
fn a_frame_shows_processes_topics_and_the_learner() {
    let mut t = Terminal::new(TestBackend::new(110, 24)).unwrap();
    t.draw(|f| render(f, &state())).unwrap();
    let text = screen_text(t.backend());
    let line = |needle: &str| {
        text.lines()
            .find(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no line with {needle:?} in\n{text}"))
            .to_string()
    };
    let core = line("sge-core");
    assert!(core.contains("1234") && core.contains("12.5") && core.contains("20.0"));
    assert!(
        core.trim_end_matches('│').trim_end().ends_with('2'),
        "{core}"
    );
    let mocap = line("sge/mocap/frame");
    for v in ["99.9", "0.1", "45", "3.0", "300"] {
        assert!(mocap.contains(v), "{v} in {mocap}");
    }
    assert!(line("sge/speech/text").contains("not published (yet)"));
    let l = line("novelty");
    assert!(l.contains("0.500") && l.contains("Mastery") && l.contains("tasks 3"));
    assert!(line("last action").contains("Press-Button"));
    assert!(line("last action").contains("Concentration"));
    assert!(line("bad values").starts_with("│! "));
    assert!(text.lines().next().unwrap().contains("prefix sge_t_"));
}

#[test]
fn learner_events_update_the_panel() {
    let mut l = LearnerView::default();
    let mut e = LearnerEvent::EMPTY;
    e.kind = LearnerEventKind::BehaviorSelected.as_u8();
    e.behavior = sge_types::LearnerBehavior::Novelty.as_u8();
    e.novelty = 0.9;
    e.task_count = 4;
    learner_event(&mut l, &e);
    assert_eq!(l.behavior, "Novelty");
    assert_eq!(l.task_count, 4);
    assert!((l.novelty - 0.9).abs() < 1e-6);
    assert_eq!(l.events, 1);
}

#[test]
fn proc_figures_of_this_process_are_read() {
    let (_, rss) = proc_sample(std::process::id()).unwrap();
    assert!(rss > 1.0, "{rss}");
    assert!(proc_sample(u32::MAX).is_none());
}

const MS: u64 = 1_000_000;

/// Issue 23: `sge top` said 128,172 Hz for a topic that publishes a few
/// samples a second: a burst of samples microseconds apart.
#[test]
fn a_bursty_topic_has_its_rate_over_wall_time() {
    // Bursts of 4 samples 20 µs apart every 500 ms, windows of 2 s.
    let mut stats = RateStats::since(0);
    let mut rate = SlidingRate::default();
    let mut start = 0;
    let mut seq = 0;
    for burst in (0..6_000).step_by(500) {
        let now = burst * MS;
        if now >= start + 2_000 * MS {
            rate.roll(stats.in_window(), start, now);
            stats = RateStats::since(now);
            start = now;
        }
        for k in 0..4 {
            let t = now + k * 20_000;
            stats.push(&SampleHeader::new(seq, t, t, 1), t);
            seq += 1;
        }
    }
    // At 6.2 s: the window from 4 s (16 samples) and the one before (16).
    let r = rate.rate_hz(stats.in_window(), start, 6_200 * MS);
    assert!((r - 32.0 / 4.2).abs() < 1e-9, "{r}");
    // Right after a roll the rate is still over seconds, not a fraction.
    let fresh = RateStats::since(6_000 * MS);
    let r = rate.rate_hz(fresh.in_window(), 6_000 * MS, 6_001 * MS);
    assert!((r - 16.0 / 2.001).abs() < 1e-9, "{r}");
    // Nothing at all: 0, not NaN.
    assert_eq!(SlidingRate::default().rate_hz(0, 5, 5), 0.0);
}
