//! A process that makes its node through sge-ipc logs nothing of
//! iceoryx2's config lookup: no "No config file was loaded" warning
//! (sge_ipc::base_config). The test runs itself again as a child process
//! and reads the child's stderr, as `sge run` keeps it in `<name>.log`.

use std::process::Command;

const CHILD_ENV: &str = "SGE_IPC_QUIET_CHILD";

#[test]
fn a_process_log_has_no_config_warning() {
    if std::env::var_os(CHILD_ENV).is_some() {
        // The child: a node, a service, a publisher, as a service process does.
        let test = sge_ipc::TestPrefix::new();
        let node = sge_ipc::node("sge-quiet", &test.prefix().config()).unwrap();
        let _p = sge_ipc::Publisher::create(&node, &sge_ipc::topic::MOCAP_FRAME, 1).unwrap();
        eprintln!("child: node made");
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .args([
            "--exact",
            "a_process_log_has_no_config_warning",
            "--nocapture",
        ])
        .env(CHILD_ENV, "1")
        // iceoryx2's default level (info): nothing hidden by a quiet level.
        .env_remove("IOX2_LOG_LEVEL")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(
        log.contains("child: node made"),
        "the child did not run: {log}"
    );
    assert!(!log.contains("No config file was loaded"), "{log}");
    assert!(!log.contains("Config::global_config"), "{log}");
}
