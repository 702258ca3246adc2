//! R4.4: the cost of one experience's learning update against the number of tasks.
//!
//! Criterion reports the throughput in task-updates per second (one
//! "element" is one task's Extend + Update). After the criterion groups, a
//! side-by-side pass measures all sizes in the same run and prints the cost
//! per task relative to 10 tasks (1.0 = perfectly linear).

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use std::time::Instant;

use criterion::{black_box, criterion_group, BenchmarkId, Criterion, Throughput};
use sge_learner::testing::SyntheticTasks;

const SIZES: [usize; 4] = [10, 100, 1_000, 10_000];

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("learning_update");
    for &n in &SIZES {
        let mut s = SyntheticTasks::new(n, 64, 7);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| black_box(s.one()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);

fn side_by_side() {
    println!("\nlearning update (R4), one experience, all sizes in this run:");
    println!(
        "{:>8} {:>14} {:>20} {:>16}",
        "tasks", "ns/experience", "task-updates/s", "cost/task vs 10"
    );
    let mut base = None;
    for &n in &SIZES {
        let mut s = SyntheticTasks::new(n, 64, 7);
        // Enough experiences for ~0.3 s per size.
        let reps = (3_000_000 / n).max(200);
        s.replay(reps / 10);
        let t = Instant::now();
        black_box(s.replay(reps));
        let ns = t.elapsed().as_nanos() as f64 / reps as f64;
        let per_task = ns / n as f64;
        let b = *base.get_or_insert(per_task);
        println!(
            "{n:>8} {ns:>14.1} {:>20.3e} {:>16.2}",
            1e9 / per_task,
            per_task / b
        );
    }
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    side_by_side();
}
