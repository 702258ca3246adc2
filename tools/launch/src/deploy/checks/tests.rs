//! `checks`' unit tests.

use super::*;

#[test]
fn limits_below_the_minimum_fail_with_a_fix() {
    let c = shm(Path::new("/dev/shm"), u64::MAX);
    assert_eq!(c.status, Status::Fail, "{c:?}");
    assert!(c.fix.as_deref().unwrap().contains("shm-size"));
    assert_eq!(shm(Path::new("/dev/shm"), 0).status, Status::Pass);
    assert_eq!(open_files(u64::MAX, u64::MAX).status, Status::Fail);
    assert_eq!(open_files(1, u64::MAX).status, Status::Warn);
    assert_eq!(open_files(1, 1).status, Status::Pass);
}

#[test]
fn a_push_to_talk_socket_needs_its_folder_and_no_other_file_there() {
    let dir = std::env::temp_dir().join(format!("sge-ptt-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sock = dir.join("ptt.sock");
    assert_eq!(audio_socket(&sock).status, Status::Pass);
    let listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    assert_eq!(
        audio_socket(&sock).status,
        Status::Pass,
        "a stale socket is fine"
    );
    drop(listener);
    let file = dir.join("not-a-socket");
    std::fs::write(&file, b"x").unwrap();
    let c = audio_socket(&file);
    assert_eq!(c.status, Status::Fail, "{c:?}");
    assert!(c.detail.contains("not a socket"), "{c:?}");
    let c = audio_socket(&dir.join("missing/ptt.sock"));
    assert_eq!(c.status, Status::Fail, "{c:?}");
    assert!(c.detail.contains("does not exist"), "{c:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_checkpoint_folder_must_be_writable_with_room() {
    let dir = std::env::temp_dir().join(format!("sge-cp-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ok = checkpoint_dir(&dir.join("a/b/cp.bin"), 1);
    assert_eq!(ok.status, Status::Pass, "{ok:?}");
    assert!(ok.detail.contains("created at the start"));
    assert_eq!(
        checkpoint_dir(&dir.join("cp.bin"), u64::MAX).status,
        Status::Fail
    );
    std::fs::remove_dir_all(&dir).unwrap();
    // /proc refuses new files, even to root.
    let c = checkpoint_dir(Path::new("/proc/sge/cp.bin"), 1);
    assert_eq!(c.status, Status::Fail, "{c:?}");
}

#[test]
fn a_held_vicon_port_and_missing_devices_fail_naming_them() {
    let held = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = held.local_addr().unwrap().to_string();
    let c = vicon_bindable(&addr);
    assert_eq!(c.status, Status::Fail);
    assert!(c.detail.contains(&addr));
    let c = vicon_stream(&addr, Duration::from_millis(10), &[]);
    assert_eq!(c.status, Status::Fail);
    let free = {
        let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        s.local_addr().unwrap().to_string()
    };
    let c = vicon_stream(&free, Duration::from_millis(100), &[]);
    assert_eq!(c.status, Status::Fail);
    assert!(c.detail.contains("no Vicon frames"), "{c:?}");
    let c = camera(&CameraPlan {
        device: "/nonexistent/video7".into(),
        width: 640,
        height: 480,
        pixel_format: "yuyv".into(),
        led_region: None,
    });
    assert_eq!(c.status, Status::Fail);
    assert!(c.detail.contains("/nonexistent/video7"));
    let c = sphinx_model(Some(Path::new("/nonexistent/model")));
    assert_eq!(c.status, Status::Fail);
    assert!(c.fix.unwrap().contains("pocketsphinx-en-us"));
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let c = motor_driver(&format!("127.0.0.1:{port}"), Duration::from_millis(500));
    assert_eq!(c.status, Status::Fail);
    assert!(c.detail.contains(&port.to_string()), "{c:?}");
}

#[test]
fn a_held_prefix_fails() {
    let prefix = format!("dchk{}_", std::process::id());
    assert_eq!(prefix_free(&prefix).status, Status::Pass);
    let lock = crate::lock::PrefixLock::acquire(&prefix).unwrap();
    // flock is per open file: a second open in this process conflicts too.
    let c = prefix_free(&prefix);
    assert_eq!(c.status, Status::Fail, "{c:?}");
    assert!(c.detail.contains(&std::process::id().to_string()));
    let path = lock.path().to_path_buf();
    drop(lock);
    let _ = std::fs::remove_file(path);
    assert_eq!(prefix_free("bad prefix!").status, Status::Fail);
}

#[test]
fn an_adapted_model_says_what_it_was_adapted_to() {
    let dir = std::env::temp_dir().join(format!("sge-model-check-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("en-us")).unwrap();
    for f in ["en-us/mdef", "en-us/means", "cmudict-en-us.dict"] {
        std::fs::write(dir.join(f), b"x").unwrap();
    }
    let c = sphinx_model(Some(&dir));
    assert_eq!(c.status, Status::Pass, "{c:?}");
    assert!(!c.detail.contains("adapted"), "{c:?}");
    let manifest = sge_hal::speech::adapt::Manifest {
        base_model: "/base".into(),
        source: "recordings:/home/teacher/enroll".into(),
        sentences: 20,
        aligned: 20,
        audio_s: 61.0,
        base_loglik_per_frame: -170.0,
        rejection: None,
        prompts: Vec::new(),
    };
    let path = dir.join(sge_hal::speech::adapt::MANIFEST);
    std::fs::write(&path, toml::to_string(&manifest).unwrap()).unwrap();
    let c = sphinx_model(Some(&dir));
    assert_eq!(c.status, Status::Pass, "{c:?}");
    assert!(
        c.detail
            .contains("adapted to recordings:/home/teacher/enroll (20 sentences)"),
        "{c:?}"
    );
    std::fs::write(&path, "sentences = [").unwrap();
    let c = sphinx_model(Some(&dir));
    assert_eq!(c.status, Status::Fail, "{c:?}");
    assert!(c.fix.unwrap().contains("sge speech enroll"));
    std::fs::remove_dir_all(&dir).unwrap();
}
