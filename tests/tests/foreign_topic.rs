//! Defect 6 (rest): a foreign client (a Python tool with iceoryx2's
//! default limits) created `sge/mocap/frame` first. `sge-vicon` cannot open
//! it; `sge run` must print the cause on its console (the topic, the limit
//! that differs, that another client created it) and exit non-zero once the
//! required process stays down. Uses the real `sge-vicon`. Wall time: a few
//! seconds.

use std::time::Duration;

use iceoryx2::prelude::*;
use sge_tests::build;
use sge_tests::graph::Graph;
use sge_types::{MocapFrame, SampleHeader};

#[test]
fn a_topic_created_first_by_a_foreign_client_is_named_and_fails_the_run() {
    let mut g = Graph::new("foreign_topic");
    // The foreign client: iceoryx2's defaults, as a tool would open it.
    let node = g.node("python-tool");
    let foreign = node
        .service_builder(&ServiceName::new("sge/mocap/frame").unwrap())
        .publish_subscribe::<MocapFrame>()
        .user_header::<SampleHeader>()
        .open_or_create()
        .expect("the foreign client creates the topic");
    let theirs = foreign.static_config().subscriber_max_buffer_size();
    let ours = sge_ipc::topic::MOCAP_FRAME.qos.subscriber_max_buffer_size;
    assert!(theirs < ours, "the defaults must fall short for this test");

    let vicon = build::bin("sge-vicon");
    let graph = format!(
        r#"
            [defaults]
            restart = "on-failure"
            max_restarts = 2
            backoff_base_ms = 50
            backoff_max_ms = 100
            [[process]]
            name = "vicon"
            binary = "{}"
            args = ["--prefix", "{{prefix}}", "--bind", "127.0.0.1:{{vicon_port}}"]
            publishes = [{{ topic = "sge/mocap/frame", type = "sge::MocapFrame" }}]
            "#,
        vicon.display()
    );
    g.start_run(&graph, &[]);
    let status = g.wait("run", Duration::from_secs(120));
    let console = g.log("run");
    let status = status.unwrap_or_else(|| panic!("sge run did not end in 120 s:\n{console}"));
    assert!(
        !status.success(),
        "sge run exited 0 though vicon stayed down:\n{console}"
    );
    assert!(
        console.contains("sge/mocap/frame"),
        "no topic named:\n{console}"
    );
    assert!(
        console.contains("another client created the topic with other limits"),
        "the console does not say another client created the topic:\n{console}"
    );
    assert!(
        console.contains(&format!(
            "subscriber_max_buffer_size {theirs} (sge needs {ours})"
        )),
        "the console does not name the limit:\n{console}"
    );
    drop(foreign);
}
