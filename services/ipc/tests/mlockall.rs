//! `SGE_MLOCKALL` (sge_ipc::realtime): the variable a graph's `mlockall =
//! true` sets. The test re-runs this test binary as a child with the
//! variable set (mlockall would lock the memory of the whole test harness),
//! and the child reports what it got.

use std::process::Command;

use sge_ipc::realtime::apply_mlockall_from_env;

const CHILD: &str = "SGE_MLOCKALL_TEST_CHILD";

/// The child side: only does something when started by the test below.
#[test]
fn child_applies_the_environment() {
    if std::env::var_os(CHILD).is_none() {
        return;
    }
    match apply_mlockall_from_env() {
        Ok(locked) => {
            let status = std::fs::read_to_string("/proc/self/status").unwrap();
            let vmlck = status
                .lines()
                .find_map(|l| l.strip_prefix("VmLck:"))
                .unwrap()
                .trim()
                .trim_end_matches(" kB")
                .to_string();
            println!("RESULT locked={locked} vmlck_kb={vmlck}");
        }
        Err(e) => println!("RESULT error={e}"),
    }
}

fn child(value: Option<&str>) -> String {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args([
        "--exact",
        "child_applies_the_environment",
        "--nocapture",
        "--test-threads=1",
    ])
    .env(CHILD, "1");
    match value {
        Some(v) => cmd.env("SGE_MLOCKALL", v),
        None => cmd.env_remove("SGE_MLOCKALL"),
    };
    let out = cmd.output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    text.lines()
        .find_map(|l| l.split_once("RESULT ").map(|(_, r)| r))
        .unwrap_or_else(|| panic!("no result from the child: {text}"))
        .to_string()
}

#[test]
fn mlockall_is_applied_when_asked_and_refusals_and_typos_are_errors() {
    // Unset or 0: nothing locked.
    for v in [None, Some("0")] {
        let r = child(v);
        assert!(r.starts_with("locked=false vmlck_kb=0"), "{v:?}: {r}");
    }
    // 1: locked, or an error naming the capability to grant.
    let r = child(Some("1"));
    if let Some(kb) = r.strip_prefix("locked=true vmlck_kb=") {
        assert!(kb.parse::<u64>().unwrap() > 0, "{r}");
    } else {
        assert!(
            r.contains("CAP_IPC_LOCK") && r.contains("LimitMEMLOCK"),
            "{r}"
        );
    }
    // Anything else is a mistake, not "off".
    let r = child(Some("yes"));
    assert!(r.starts_with("error=") && r.contains("\"yes\""), "{r}");
}
