//! R1 on the core's hot path: `BeliefStore::update` (one sensor sample's
//! readings merged into beliefs), `BeliefStore::snapshot` (the state, R1.4)
//! and `Learner::perceive` in steady state (readings that confirm what is
//! known: no snapshot, no allocation).
//!
//! After the criterion groups, a side-by-side pass measures all of them in
//! the same run and prints each as a ratio to the update of the paper box's
//! 16 readings, so a regression shows as a ratio that moved, whatever the
//! machine.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use std::time::Instant;

use criterion::{black_box, criterion_group, BenchmarkId, Criterion};
use sge_learner::belief::{BeliefStore, PerceptReading};
use sge_learner::vocab::Vocabulary;
use sge_learner::{ActionSpec, Learner, LearnerConfig};

const OBJECTS: [&str; 8] = [
    "button", "switch", "slider", "lid", "led", "speaker", "lever", "door",
];

/// `objects` objects, each with a type, a state, a colour and a location:
/// 4 readings per object, like the paper box's perception.
fn readings(objects: usize) -> Vec<PerceptReading<'static>> {
    let mut out = Vec::new();
    for (i, name) in OBJECTS.iter().cycle().take(objects).enumerate() {
        let loc = Some([i as f64 * 150.0, 0.0, 30.0]);
        for (percept, value) in [
            ("toy", "box"),
            ("type", *name),
            ("state", "off"),
            ("color", "red"),
        ] {
            out.push(PerceptReading {
                source: name,
                location_mm: loc,
                percept,
                value,
                match_value: 1.0,
            });
        }
    }
    out
}

fn warm_store(r: &[PerceptReading<'_>]) -> (BeliefStore, Vocabulary) {
    let cfg = LearnerConfig::default();
    let mut store = BeliefStore::new(&cfg);
    let mut vocab = Vocabulary::default();
    store.update(&mut vocab, 0.0, r);
    (store, vocab)
}

fn warm_learner(r: &[PerceptReading<'_>]) -> Learner {
    let actions = vec![ActionSpec::new("Press", Some("button"))];
    let mut l = Learner::new(LearnerConfig::default(), actions, 1).expect("learner");
    l.perceive(0.0, r);
    l
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("belief_update");
    for objects in [4, 8] {
        let r = readings(objects);
        let (mut store, mut vocab) = warm_store(&r);
        let mut t = 0.0;
        g.bench_with_input(BenchmarkId::from_parameter(r.len()), &r, |b, r| {
            b.iter(|| {
                t += 0.01;
                black_box(store.update(&mut vocab, t, black_box(r)))
            })
        });
    }
    g.finish();
    let r = readings(4);
    let (store, _) = warm_store(&r);
    c.bench_function("belief_snapshot/4_beliefs", |b| {
        b.iter(|| black_box(store.snapshot(black_box(0.5))))
    });
    let mut l = warm_learner(&r);
    let mut t = 0.0;
    c.bench_function("learner_perceive_steady/16_readings", |b| {
        b.iter(|| {
            t += 0.01;
            black_box(l.perceive(t, black_box(&r)))
        })
    });
}

criterion_group!(benches, bench);

/// ns per call of `f`, over about 0.3 s.
fn ns_per(mut f: impl FnMut()) -> f64 {
    for _ in 0..10_000 {
        f();
    }
    let reps = 300_000;
    let start = Instant::now();
    for _ in 0..reps {
        f();
    }
    start.elapsed().as_nanos() as f64 / f64::from(reps)
}

fn side_by_side() {
    println!("\nperception (R1), this run, ratio to belief_update/16:");
    let r16 = readings(4);
    let r32 = readings(8);
    let (mut s16, mut v16) = warm_store(&r16);
    let (mut s32, mut v32) = warm_store(&r32);
    let mut t = 0.0;
    let u16 = ns_per(|| {
        t += 0.01;
        black_box(s16.update(&mut v16, t, &r16));
    });
    // The snapshot is taken where s16's beliefs are fresh.
    let t16 = t;
    let u32_ = ns_per(|| {
        t += 0.01;
        black_box(s32.update(&mut v32, t, &r32));
    });
    let snap = ns_per(|| {
        black_box(s16.snapshot(t16));
    });
    let mut l = warm_learner(&r16);
    let perceive = ns_per(|| {
        t += 0.01;
        black_box(l.perceive(t, &r16));
    });
    for (name, ns) in [
        ("belief_update/16", u16),
        ("belief_update/32", u32_),
        ("belief_snapshot/4_beliefs", snap),
        ("learner_perceive_steady/16", perceive),
    ] {
        println!("{name:>28} {ns:>9.1} ns {:>6.2}×", ns / u16);
    }
}

fn main() {
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    side_by_side();
}
