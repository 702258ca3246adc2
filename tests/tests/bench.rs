//! `sge bench --quick`: every suite runs against the real binaries and
//! writes the JSON fields docs/performance.md and issue 10 name, with
//! numbers in them, and the report's Markdown and SVGs. No latency is
//! asserted: figures come from benchmark runs, not from tests.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value;
use sge_tests::{build, graph::Graph, read_json};

fn num(v: &Value, path: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {v}"))
}

/// A latency that was measured: a number, finite and positive.
fn measured(row: &Value, field: &str) {
    let x = num(&row[field], field);
    assert!(x.is_finite() && x > 0.0, "{field} = {x} in {row}");
}

/// Runs `sge bench --quick` to the end; its graph, its JSON and its report folder.
fn run_quick_bench() -> (Graph, Value, PathBuf) {
    // `sge bench` starts `sge run` (the whole graph) and the services.
    build::ensure_built();
    let sge = build::bin("sge");
    let mut g = Graph::new("bench");
    let json = g.path("bench.json");
    let report = g.path("report");
    let prefix = g.prefix().to_string();
    g.spawn(
        "bench",
        &sge,
        &[
            "bench",
            "--quick",
            "--prefix",
            &prefix,
            "--json",
            json.to_str().expect("utf-8 path"),
            "--report",
            report.to_str().expect("utf-8 path"),
        ],
    );
    let status = g.wait("bench", Duration::from_secs(600));
    assert!(
        status.is_some_and(|s| s.success()),
        "sge bench failed: {status:?}\n{}",
        g.log("bench")
    );
    let v = read_json(&json);
    (g, v, report)
}

/// Checks the machine description and the quick flag.
fn check_machine(v: &Value) {
    let m = &v["machine"];
    assert!(!m["cpu"].as_str().unwrap_or("").is_empty(), "{m}");
    assert!(!m["kernel"].as_str().unwrap_or("").is_empty(), "{m}");
    assert!(num(&m["cores"], "cores") >= 1.0);
    assert_eq!(m["load_start"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["quick"], Value::Bool(true));
}

/// Checks the hop suite: every payload type in both modes, every latency measured.
fn check_hop(s: &Value) {
    let hop = s["hop"].as_array().expect("suites.hop");
    assert_eq!(hop.len(), 2 * 11, "every payload type, poll and event");
    for mode in ["poll", "event"] {
        assert_eq!(hop.iter().filter(|r| r["mode"] == mode).count(), 11);
    }
    for r in hop {
        assert!(
            r["topic"].as_str().is_some_and(|t| t.starts_with("sge/")),
            "{r}"
        );
        for f in [
            "raw_p50_us",
            "raw_p99_us",
            "sge_p50_us",
            "sge_p99_us",
            "ratio_p50",
            "ratio_p99",
            "raw_send_p50_us",
            "sge_send_p50_us",
        ] {
            measured(r, f);
        }
    }
}

/// Checks the payload suite: every size in both modes, every latency measured.
fn check_payload(s: &Value) {
    let payload = s["payload"].as_array().expect("suites.payload");
    assert_eq!(payload.len(), 8, "4 sizes × 2 modes");
    for r in payload {
        for f in [
            "raw_p50_us",
            "sge_p50_us",
            "raw_p99_us",
            "sge_p99_us",
            "fill_p50_us",
        ] {
            measured(r, f);
        }
    }
    let bytes: Vec<u64> = payload.iter().filter_map(|r| r["bytes"].as_u64()).collect();
    for b in [64, 4096, 921_600, 6_220_800] {
        assert!(bytes.contains(&b), "{b} B missing: {bytes:?}");
    }
    assert_eq!(s["payload_ratio_6mb_64b"].as_array().map(Vec::len), Some(2));
}

/// Checks the chain suite: the ingest and reaction paths, with samples and latencies.
fn check_chain(s: &Value) {
    let chain = s["chain"].as_array().expect("suites.chain");
    assert!(chain.len() >= 3, "{chain:?}");
    for r in chain {
        assert!(r["n"].as_u64().unwrap_or(0) > 0, "no samples: {r}");
        for f in ["p50_us", "p99_us", "raw_sum_p99_us"] {
            measured(r, f);
        }
        assert!(r["name"].as_str().is_some());
    }
    for name in ["ingest", "reaction"] {
        assert!(
            chain
                .iter()
                .any(|r| r["name"].as_str().is_some_and(|n| n.starts_with(name))),
            "no {name} path"
        );
    }
}

/// Checks the memory suite: three sizes, each process's RSS measured.
fn check_memory(s: &Value) {
    let sizes = s["memory"]["sizes"]
        .as_array()
        .expect("suites.memory.sizes");
    assert_eq!(sizes.len(), 3);
    for size in sizes {
        measured(size, "total_mb");
        let procs = size["per_process"].as_array().expect("per_process");
        assert!(
            procs.len() >= 6,
            "every process of the SELF graph: {procs:?}"
        );
        for p in procs {
            measured(p, "rss_mb");
        }
    }
}

/// Checks the idle suite: a CPU share per process.
fn check_idle(s: &Value) {
    let idle = s["idle"]["cpu_percent"]
        .as_array()
        .expect("suites.idle.cpu_percent");
    assert!(idle.len() >= 6, "{idle:?}");
    for p in idle {
        let c = num(&p["cpu_percent"], "cpu_percent");
        assert!(c.is_finite() && c >= 0.0, "{p}");
    }
}

/// Checks the report's Markdown and SVG files.
fn check_report(report: &Path) {
    for f in [
        "bench.md",
        "bench.json",
        "hop_cdf_poll.svg",
        "hop_cdf_event.svg",
        "payload_cdf_poll.svg",
        "payload_sweep.svg",
        "chain_cdf.svg",
    ] {
        let p = report.join(f);
        let len = std::fs::metadata(&p).map_or(0, |m| m.len());
        assert!(len > 200, "{} missing or empty", p.display());
    }
    let md = std::fs::read_to_string(report.join("bench.md")).expect("bench.md");
    assert!(
        md.contains("payload_sweep.svg") && md.contains("machine:"),
        "{md}"
    );
}

#[test]
fn quick_bench_produces_every_suite_with_the_documented_fields() {
    let (_g, v, report) = run_quick_bench();
    check_machine(&v);
    let s = &v["suites"];
    check_hop(s);
    check_payload(s);
    check_chain(s);
    check_memory(s);
    check_idle(s);
    check_report(&report);
}
