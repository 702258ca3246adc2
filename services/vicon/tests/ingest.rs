//! Fault injection against a real `ViconService` on an ephemeral loopback
//! port: every malformed kind is rejected and counted while the good
//! datagrams around it still arrive on `sge/mocap/frame`; a 10× flood
//! neither panics nor loses count. Each test has its own iceoryx2 prefix
//! (`TestPrefix`, files removed on drop). Wall time: about 4 s.

use std::net::{SocketAddr, UdpSocket};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use clap::Parser;
use sge_hal::vicon::faults::{self, Malformation, NOMINAL_RATE_HZ};
use sge_ipc::{topic, Stop, Subscriber, TestPrefix};
use sge_vicon::{ViconArgs, ViconService, ViconServiceStats};

struct Running {
    addr: SocketAddr,
    stop: Stop,
    handle: JoinHandle<ViconServiceStats>,
}

fn start(t: &TestPrefix) -> Running {
    let prefix = t.prefix().as_str().to_string();
    let stop = Stop::new();
    let (tx, rx) = mpsc::channel();
    let s = stop.clone();
    let handle = std::thread::spawn(move || {
        let args =
            ViconArgs::parse_from(["sge-vicon", "--prefix", &prefix, "--bind", "127.0.0.1:0"]);
        let service = ViconService::new(&args).unwrap();
        tx.send(service.local_addr().unwrap()).unwrap();
        service.run_with_stats(&s).unwrap()
    });
    let addr = rx.recv_timeout(Duration::from_secs(10)).unwrap();
    Running { addr, stop, handle }
}

impl Running {
    /// Stops the service; call once the test saw the last datagram it sent
    /// published (so every datagram before it was read).
    fn finish(self) -> ViconServiceStats {
        self.stop.request();
        self.handle.join().unwrap()
    }
}

#[test]
fn every_malformed_kind_is_rejected_and_counted_while_good_frames_arrive() {
    let t = TestPrefix::new();
    let vicon = start(&t);
    let node = sge_ipc::node("sge-vicon-ingest-test", t.config()).unwrap();
    let mocap = Subscriber::create(&node, &topic::MOCAP_FRAME).unwrap();

    let to = vicon.addr;
    let sender = std::thread::spawn(move || {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        // 5 of each kind, each after a good datagram, 2 ms apart.
        faults::send_malformed(
            &sock,
            to,
            &Malformation::ALL,
            30,
            1000,
            Duration::from_millis(2),
        )
        .unwrap()
    });

    let mut frames = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while frames.len() < 31 && Instant::now() < deadline {
        mocap
            .drain(|_, f| {
                assert_eq!(f.bodies().len(), 4, "{f:?}");
                frames.push(f.frame_number);
            })
            .unwrap();
        std::thread::sleep(Duration::from_micros(200));
    }
    let report = sender.join().unwrap();
    let stats = vicon.finish();

    // Every good datagram around the bad ones arrived, in order, and
    // nothing else did.
    assert_eq!(frames, report.good_frames, "{stats:?}");
    assert_eq!(report.good_sent, 31);
    assert_eq!(report.bad_total(), 30);
    let rx = stats.receiver;
    assert_eq!(rx.datagrams, 61, "{stats:?}");
    assert_eq!(rx.accepted, 31);
    assert_eq!(stats.published, 31);
    assert_eq!(stats.publish_errors, 0);
    for (m, sent) in Malformation::ALL.iter().zip(report.bad_sent) {
        assert_eq!(sent, 5);
        assert_eq!(rx.errors.get(m.kind_name()), Some(sent), "{m:?}: {rx:?}");
    }
    assert_eq!(rx.errors.total(), 30);
    // Consecutive good frames: no gap, and the rate was measured.
    assert_eq!(rx.missed_frames, 0);
    assert!(rx.rate_hz > 0.0);
}

#[test]
fn a_ten_times_flood_is_handled_and_counts_add_up() {
    let t = TestPrefix::new();
    let vicon = start(&t);
    let node = sge_ipc::node("sge-vicon-flood-test", t.config()).unwrap();
    let mocap = Subscriber::create(&node, &topic::MOCAP_FRAME).unwrap();

    let to = vicon.addr;
    let rate = 10.0 * NOMINAL_RATE_HZ;
    let sender = std::thread::spawn(move || {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        faults::flood(&sock, to, rate, Duration::from_secs(2), u64::MAX, 1).unwrap()
    });
    let mut seen = 0u64;
    let mut last = 0u32;
    while !sender.is_finished() {
        mocap
            .drain(|_, f| {
                assert!(f.frame_number > last, "frames in order");
                last = f.frame_number;
                seen += 1;
            })
            .unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    let sent = sender.join().unwrap();
    // The last datagram sent is the newest sample: once it is published,
    // every datagram before it was read.
    let deadline = Instant::now() + Duration::from_secs(30);
    while last < sent.last_frame && Instant::now() < deadline {
        mocap
            .drain(|_, f| {
                last = last.max(f.frame_number);
                seen += 1;
            })
            .unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    let stats = vicon.finish();
    let rx = stats.receiver;
    eprintln!(
        "flood: sent {} at {:.0} Hz; service read {}, accepted {}, published {}, \
         measured rate {:.0} Hz, missed {}; subscriber saw {}",
        sent.sent,
        sent.achieved_hz,
        rx.datagrams,
        rx.accepted,
        stats.published,
        rx.rate_hz,
        rx.missed_frames,
        seen
    );
    assert!(sent.achieved_hz > 0.8 * rate, "{sent:?}");
    // Where loss is measured: the kernel may drop datagrams before the
    // socket reads them (sent − datagrams, also seen as frame gaps); after
    // that every datagram is accounted for exactly once.
    let kernel_dropped = sent.sent - rx.datagrams;
    assert_eq!(rx.accepted + rx.errors.total(), rx.datagrams);
    assert_eq!(rx.errors.total(), 0);
    assert_eq!(stats.published + stats.publish_errors, rx.accepted);
    assert_eq!(
        rx.frames + rx.missed_frames,
        u64::from(last_frame(&sent)),
        "{rx:?}"
    );
    assert!(
        kernel_dropped * 20 <= sent.sent,
        "more than 5 % lost: {stats:?}"
    );
    // The subscriber's buffer (4) may overflow if it is slow; it never sees more.
    assert!(seen <= stats.published);
    assert!(rx.rate_hz > 0.5 * rate && rx.rate_hz < 2.0 * rate, "{rx:?}");
}

fn last_frame(r: &faults::FloodReport) -> u32 {
    r.last_frame - r.first_frame + 1
}
