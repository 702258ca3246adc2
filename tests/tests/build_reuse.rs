//! The system tests' one build of the binaries (`sge_tests::build`) is the
//! workspace's test build: it builds every `[[bin]]` of the workspace, and
//! done twice it compiles nothing the second time, so under
//! `cargo test --workspace` it adds nothing to what the test run built.
//!
//! Before, each test built its own packages' binaries (`cargo build --bins
//! -p sge-tools`), which resolved and hashed dependencies differently, so
//! three or four copies of nearly every crate filled CI's disk.

use sge_tests::build;

/// Runs Cargo with `args` in the workspace, with JSON messages; returns the
/// `compiler-artifact` messages.
fn artifacts(args: &[String]) -> Vec<serde_json::Value> {
    let out = build::cargo()
        .args(args)
        .arg("--message-format=json")
        .output()
        .expect("cannot run cargo");
    assert!(
        out.status.success(),
        "cargo {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|m| m["reason"] == "compiler-artifact")
        .collect()
}

/// Whether a Cargo target (of `cargo metadata` or an artifact message) is
/// a `[[bin]]`.
fn is_bin(target: &serde_json::Value) -> bool {
    target["kind"]
        .as_array()
        .is_some_and(|k| k.iter().any(|k| k == "bin"))
}

#[test]
fn the_test_build_builds_every_binary_and_is_then_fresh() {
    let dir = build::profile_dir();
    let args = build::build_args(&dir);
    // Built here when this test runs alone; fresh under `cargo test --workspace`.
    artifacts(&args);
    let again = artifacts(&args);
    let compiled: Vec<&str> = again
        .iter()
        .filter(|m| m["fresh"] == false)
        .filter_map(|m| m["package_id"].as_str())
        .collect();
    assert!(
        compiled.is_empty(),
        "the second test build compiled {} units again: {compiled:?}",
        compiled.len()
    );

    // Every `[[bin]]` of the workspace, from its manifests.
    let out = build::cargo()
        .args(["metadata", "--no-deps", "--format-version", "1"])
        .output()
        .expect("cannot run cargo metadata");
    assert!(out.status.success(), "cargo metadata failed");
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata JSON");
    let bins: Vec<String> = meta["packages"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|p| p["targets"].as_array().cloned().unwrap_or_default())
        .filter(is_bin)
        .filter_map(|t| t["name"].as_str().map(str::to_string))
        .collect();
    assert!(
        bins.len() >= 8,
        "expected the graph's binaries, got {bins:?}"
    );
    let executables: Vec<&str> = again
        .iter()
        .filter(|m| is_bin(&m["target"]))
        .filter(|m| m["profile"]["test"] == false)
        .filter_map(|m| m["target"]["name"].as_str())
        .collect();
    for name in &bins {
        assert!(
            executables.contains(&name.as_str()),
            "`{}` is not built by the test build (its package needs an integration test): {executables:?}",
            name
        );
        assert!(dir.join(name).is_file(), "{name} not in {}", dir.display());
    }
}
