//! The Vicon ingest's hot functions: `parse` (one datagram → a packet) and
//! `ViconReceiver::receive` (parse + frame order, gaps, rate), on the paper
//! box's 4-object datagram (305 B).
//!
//! After the criterion groups, a side-by-side pass measures both in the same
//! run and prints the receiver's cost as a ratio to `parse` alone (what the
//! bookkeeping adds), so a regression shows as a ratio that moved.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use std::time::Instant;

use criterion::{black_box, criterion_group, Criterion, Throughput};
use sge_hal::vicon::faults::sample_packet;
use sge_hal::vicon::{encode, parse, ViconReceiver};

fn bench(c: &mut Criterion) {
    let b = encode(&sample_packet(1));
    let mut g = c.benchmark_group("vicon");
    g.throughput(Throughput::Bytes(b.len() as u64));
    g.bench_function("parse/4_objects", |bench| {
        bench.iter(|| black_box(parse(black_box(&b))))
    });
    let mut rx = ViconReceiver::new();
    let mut d = b.clone();
    let mut i = 0u32;
    g.bench_function("receive/4_objects", |bench| {
        bench.iter(|| {
            i = i.wrapping_add(1);
            d[..4].copy_from_slice(&i.to_le_bytes());
            black_box(rx.receive(black_box(&d), u64::from(i) * 1_000_000))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);

fn side_by_side() {
    let b = encode(&sample_packet(1));
    let n = 1_000_000u32;
    let start = Instant::now();
    for _ in 0..n {
        black_box(parse(black_box(&b))).ok();
    }
    let parse_ns = start.elapsed().as_nanos() as f64 / f64::from(n);
    let mut rx = ViconReceiver::new();
    let mut d = b.clone();
    let start = Instant::now();
    for i in 0..n {
        d[..4].copy_from_slice(&(i + 1).to_le_bytes());
        black_box(rx.receive(black_box(&d), u64::from(i) * 1_000_000)).ok();
    }
    let rx_ns = start.elapsed().as_nanos() as f64 / f64::from(n);
    println!(
        "\nVicon ingest, {} B datagram, 4 objects, this run:",
        b.len()
    );
    println!("{:>20} {parse_ns:>8.1} ns  1.00×", "parse");
    println!(
        "{:>20} {rx_ns:>8.1} ns  {:.2}×",
        "receiver",
        rx_ns / parse_ns
    );
}

fn main() {
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    side_by_side();
}
