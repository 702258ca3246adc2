//! Tests of the Vicon object-stream parser, encoder and receiver.

use proptest::prelude::*;

use super::*;

fn packet(frame: u32, names: &[&str]) -> ViconPacket {
    let mut p = ViconPacket::new(frame);
    for (i, n) in names.iter().enumerate() {
        let f = i as f64;
        p.try_push(ViconObject::new(n, [f, -f * 2.0, 30.5], [0.1 * f, -0.2, 1.5]).unwrap())
            .unwrap();
    }
    p
}

/// Offset of item `i`'s first byte.
fn item_at(i: usize) -> usize {
    HEADER_LEN + i * OBJECT_ITEM_LEN
}

#[test]
fn layout_is_the_vicon_layout() {
    let p = packet(0x0403_0201, &["button"]);
    let b = encode(&p);
    assert_eq!(b.len(), 80);
    assert_eq!(&b[..5], &[1, 2, 3, 4, 1]); // little-endian frame, 1 item
    assert_eq!(b[5], 0); // object
    assert_eq!(&b[6..8], &[72, 0]); // data size, little-endian
    assert_eq!(&b[8..14], b"button");
    assert!(b[14..32].iter().all(|&x| x == 0)); // NUL-padded
    assert_eq!(f64::from_le_bytes(b[32..40].try_into().unwrap()), 0.0);
    assert_eq!(f64::from_le_bytes(b[48..56].try_into().unwrap()), 30.5);
    assert_eq!(f64::from_le_bytes(b[72..80].try_into().unwrap()), 1.5);
}

#[test]
fn empty_packet_round_trips() {
    let b = encode(&ViconPacket::new(7));
    assert_eq!(b, vec![7, 0, 0, 0, 0]);
    assert_eq!(parse(&b).unwrap().objects().len(), 0);
}

#[test]
fn quaternion_follows_nalgebra_euler_convention() {
    // Pure rotations about each axis.
    let o = ViconObject::new("a", [0.0; 3], [1.2, 0.0, 0.0]).unwrap();
    let q = o.rotation_quat();
    assert!((q[0] - 0.6f64.sin()).abs() < 1e-12 && (q[3] - 0.6f64.cos()).abs() < 1e-12);
    let o = ViconObject::new("a", [0.0; 3], [0.0, 0.0, -0.5]).unwrap();
    let q = o.rotation_quat();
    assert!((q[2] + 0.25f64.sin()).abs() < 1e-12);
    // R = Rz·Ry·Rx: compare with nalgebra directly for a mixed rotation.
    let o = ViconObject::new("a", [0.0; 3], [0.3, -0.7, 2.0]).unwrap();
    let q = o.rotation_quat();
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 2.0);
    let v = nalgebra::Vector3::new(1.0, 2.0, 3.0);
    let qn = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3], q[0], q[1], q[2],
    ));
    assert!((r * v - qn * v).norm() < 1e-9);
    let norm: f64 = q.iter().map(|x| x * x).sum();
    assert!((norm - 1.0).abs() < 1e-12 && q[3] >= 0.0);
}

#[test]
fn names_are_validated_when_built() {
    assert_eq!(
        ViconObject::new("", [0.0; 3], [0.0; 3]),
        Err(ViconBuildError::BadName(NameDefect::Empty))
    );
    assert!(ViconObject::new(&"x".repeat(23), [0.0; 3], [0.0; 3]).is_ok());
    assert_eq!(
        ViconObject::new(&"x".repeat(24), [0.0; 3], [0.0; 3]),
        Err(ViconBuildError::BadName(NameDefect::TooLong))
    );
    assert!(ViconObject::new("a\0b", [0.0; 3], [0.0; 3]).is_err());
    let mut p = ViconPacket::new(0);
    for _ in 0..MAX_OBJECTS {
        p.try_push(ViconObject::new("a", [0.0; 3], [0.0; 3]).unwrap())
            .unwrap();
    }
    assert_eq!(
        p.try_push(ViconObject::new("a", [0.0; 3], [0.0; 3]).unwrap()),
        Err(ViconBuildError::Full)
    );
    let b = encode(&p);
    assert_eq!(parse(&b).unwrap().objects().len(), 32);
    assert_eq!(encode_into(&p, &mut [0u8; 10]), Err(b.len()));
}

#[test]
fn every_defect_has_its_own_kind() {
    let good = encode(&packet(5, &["button", "lid"]));
    assert!(parse(&good).is_ok());

    // Truncated: header, item header, item data.
    for cut in [0, 4, 5, 6, 40, good.len() - 1] {
        assert!(
            matches!(parse(&good[..cut]), Err(ViconParseError::Truncated { got, .. }) if got == cut),
            "cut at {cut}"
        );
    }
    // Size mismatch.
    let mut b = good.clone();
    b[item_at(1) + 1] = 71;
    assert_eq!(
        parse(&b),
        Err(ViconParseError::SizeMismatch { item: 1, size: 71 })
    );
    // Unknown item id.
    let mut b = good.clone();
    b[item_at(0)] = 3;
    assert_eq!(
        parse(&b),
        Err(ViconParseError::UnknownItemId { item: 0, id: 3 })
    );
    // Non-finite translation and rotation.
    for (field, v) in [(0, f64::NAN), (2, f64::INFINITY), (5, f64::NEG_INFINITY)] {
        let mut b = good.clone();
        let at = item_at(1) + 27 + 8 * field;
        b[at..at + 8].copy_from_slice(&v.to_le_bytes());
        assert_eq!(parse(&b), Err(ViconParseError::NonFinite { item: 1 }));
    }
    // Bad names: not UTF-8, no NUL, empty.
    let name_at = item_at(0) + 3;
    let mut b = good.clone();
    b[name_at] = 0xff;
    assert_eq!(
        parse(&b),
        Err(ViconParseError::BadName {
            item: 0,
            defect: NameDefect::NotUtf8
        })
    );
    let mut b = good.clone();
    b[name_at..name_at + 24].fill(b'x');
    assert_eq!(
        parse(&b),
        Err(ViconParseError::BadName {
            item: 0,
            defect: NameDefect::NoNul
        })
    );
    let mut b = good.clone();
    b[name_at..name_at + 24].fill(0);
    assert_eq!(
        parse(&b),
        Err(ViconParseError::BadName {
            item: 0,
            defect: NameDefect::Empty
        })
    );
    // Bytes after the first NUL are ignored.
    let mut b = good.clone();
    b[name_at + 20] = 0xff;
    assert_eq!(parse(&b).unwrap().objects()[0].name(), "button");
    // Too many items.
    let mut b = good.clone();
    b[4] = 33;
    assert_eq!(
        parse(&b),
        Err(ViconParseError::TooManyItems { count: 33, max: 32 })
    );
    // Trailing bytes.
    let mut b = good.clone();
    b.push(0);
    assert_eq!(
        parse(&b),
        Err(ViconParseError::TrailingBytes { items: 2, extra: 1 })
    );
}

#[test]
fn receiver_rejects_stale_frames_and_counts_gaps_and_rate() {
    let mut rx = ViconReceiver::new();
    let ms = 1_000_000u64;
    rx.receive(&encode(&packet(100, &["a"])), 0).unwrap();
    // Same frame again (a frame split across datagrams): accepted.
    rx.receive(&encode(&packet(100, &["b"])), ms).unwrap();
    assert_eq!(rx.stats().frames, 1);
    // Older: stale.
    assert_eq!(
        rx.receive(&encode(&packet(99, &["a"])), 2 * ms),
        Err(ViconParseError::StaleFrame {
            frame: 99,
            last: 100
        })
    );
    for f in 101..=110u32 {
        rx.receive(&encode(&packet(f, &["a"])), u64::from(f - 100) * 10 * ms)
            .unwrap();
    }
    assert!(
        (rx.stats().rate_hz - 100.0).abs() < 1e-6,
        "{:?}",
        rx.stats()
    );
    // Skip 111..=114.
    rx.receive(&encode(&packet(115, &[])), 150 * ms).unwrap();
    let s = *rx.stats();
    assert_eq!((s.missed_frames, s.gap_events, s.largest_gap), (4, 1, 4));
    assert_eq!(s.errors.get("stale_frame"), Some(1));
    assert_eq!(s.errors.total(), 1);
    // Malformed datagrams are counted by kind too.
    assert!(rx.receive(&[1, 2], 160 * ms).is_err());
    assert_eq!(rx.stats().errors.get("truncated"), Some(1));
    assert_eq!(rx.stats().datagrams, 15);
    assert_eq!(rx.stats().accepted, 13);
    // A jump far ahead is held until the next frame confirms it…
    assert!(matches!(
        rx.receive(&encode(&packet(50_000, &[])), 170 * ms),
        Err(ViconParseError::FrameJump {
            frame: 50_000,
            last: 115
        })
    ));
    rx.receive(&encode(&packet(50_001, &[])), 171 * ms).unwrap();
    assert_eq!(rx.last_frame(), Some(50_001));
    // A sender restart (a frame far in the past) resynchronises.
    rx.receive(&encode(&packet(1, &[])), 180 * ms).unwrap();
    assert_eq!(rx.stats().restarts, 1);
    assert_eq!(rx.last_frame(), Some(1));
    assert!(rx.receive(&encode(&packet(0, &[])), 181 * ms).is_err());
    // …but within the window it is a stale frame.
    let mut rx = ViconReceiver::with_restart_window(10);
    rx.receive(&encode(&packet(115, &[])), 0).unwrap();
    assert!(rx.receive(&encode(&packet(105, &[])), 1).is_err());
    assert!(rx.receive(&encode(&packet(104, &[])), 2).is_ok());
    assert_eq!(rx.stats().restarts, 1);
}

/// One datagram numbered far ahead costs itself, not the stream: the real
/// frames after it are accepted (they made every later frame stale before);
/// a real jump costs one frame and the stream follows it.
#[test]
fn one_datagram_numbered_ahead_does_not_stop_the_stream() {
    let mut rx = ViconReceiver::new();
    let ms = 1_000_000u64;
    for f in 1..=100u32 {
        rx.receive(&encode(&packet(f, &["a"])), u64::from(f) * 10 * ms)
            .unwrap();
    }
    // A bad datagram 500 frames ahead (within the restart window).
    assert!(matches!(
        rx.receive(&encode(&packet(600, &["a"])), 1005 * ms),
        Err(ViconParseError::FrameJump { .. })
    ));
    for f in 101..=350u32 {
        rx.receive(&encode(&packet(f, &["a"])), u64::from(f) * 10 * ms)
            .unwrap_or_else(|e| panic!("frame {f}: {e}"));
    }
    let s = *rx.stats();
    assert_eq!(s.errors.get("frame_jump"), Some(1));
    assert_eq!(s.errors.get("stale_frame"), Some(0));
    assert_eq!((s.frames, s.missed_frames), (350, 0));
    // A real jump: held once, then followed; the held frame is counted lost.
    assert!(rx
        .receive(&encode(&packet(2_000, &["a"])), 3600 * ms)
        .is_err());
    rx.receive(&encode(&packet(2_001, &["a"])), 3610 * ms)
        .unwrap();
    rx.receive(&encode(&packet(2_002, &["a"])), 3620 * ms)
        .unwrap();
    let s = *rx.stats();
    assert_eq!(rx.last_frame(), Some(2_002));
    assert_eq!(s.missed_frames, 2_000 - 350);
}

#[test]
fn receiver_handles_frame_number_wraparound() {
    let mut rx = ViconReceiver::new();
    rx.receive(&encode(&ViconPacket::new(u32::MAX - 1)), 0)
        .unwrap();
    rx.receive(&encode(&ViconPacket::new(1)), 1).unwrap(); // u32::MAX and 0 missed
    assert_eq!(rx.stats().missed_frames, 2);
    assert_eq!(rx.stats().restarts, 0);
    assert!(matches!(
        rx.receive(&encode(&ViconPacket::new(u32::MAX)), 2),
        Err(ViconParseError::StaleFrame { .. })
    ));
}

#[test]
fn udp_source_receives_and_reports_busy_ports() {
    let rx = ViconUdpSource::bind(
        "127.0.0.1:0".parse().unwrap(),
        std::time::Duration::from_millis(200),
    )
    .unwrap();
    let addr = rx.local_addr().unwrap();
    let busy = ViconUdpSource::bind(addr, std::time::Duration::from_millis(10)).unwrap_err();
    assert!(matches!(busy, ViconBindError::AddrInUse { .. }));
    assert!(busy.to_string().contains("--bind"), "{busy}");
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let bytes = encode(&packet(9, &["slider"]));
    tx.send_to(&bytes, addr).unwrap();
    let mut buf = [0u8; MAX_DATAGRAM];
    let (n, _) = rx.recv(&mut buf).unwrap().unwrap();
    assert_eq!(parse(&buf[..n]).unwrap().objects()[0].name(), "slider");
    assert!(rx.recv(&mut buf).unwrap().is_none()); // timeout, not an error
}

fn name_strategy() -> impl Strategy<Value = String> {
    // 1..=23 bytes of UTF-8 without NUL (multi-byte characters included).
    "[a-zA-Z0-9_\\-é€]{1,7}".prop_filter("fits", |s| s.len() < NAME_LEN)
}

fn object_strategy() -> impl Strategy<Value = ViconObject> {
    (
        name_strategy(),
        prop::array::uniform3(-1e6f64..1e6),
        prop::array::uniform3(-10f64..10.0),
    )
        .prop_map(|(n, t, r)| ViconObject::new(&n, t, r).unwrap())
}

fn packet_strategy() -> impl Strategy<Value = ViconPacket> {
    (
        any::<u32>(),
        prop::collection::vec(object_strategy(), 0..=MAX_OBJECTS),
    )
        .prop_map(|(f, objs)| {
            let mut p = ViconPacket::new(f);
            for o in objs {
                p.try_push(o).unwrap();
            }
            p
        })
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..3000)) {
        let _ = parse(&bytes);
        let mut rx = ViconReceiver::new();
        let _ = rx.receive(&bytes, 0);
        let _ = rx.receive(&bytes, 1);
    }

    #[test]
    fn mutated_packets_never_panic(
        p in packet_strategy(),
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 0..8),
    ) {
        let mut b = encode(&p);
        for (at, v) in flips {
            if !b.is_empty() {
                let n = b.len();
                b[at % n] = v;
            }
        }
        let _ = parse(&b);
    }

    #[test]
    fn encode_parse_round_trips(p in packet_strategy()) {
        let b = encode(&p);
        prop_assert_eq!(b.len(), p.encoded_len());
        let q = parse(&b).unwrap();
        prop_assert_eq!(q, p);
        for (a, b) in q.objects().iter().zip(p.objects()) {
            prop_assert_eq!(a.name(), b.name());
        }
    }

    #[test]
    fn every_malformation_is_detected_as_its_kind(
        p in packet_strategy().prop_filter("has objects", |p| !p.objects().is_empty()),
        pick in any::<usize>(),
        kind in 0usize..8,
        value in any::<u8>(),
    ) {
        let n = p.objects().len();
        let item = pick % n;
        let mut b = encode(&p);
        let at = item_at(item);
        let expect = match kind {
            0 => {
                b.truncate(pick % b.len());
                0
            }
            1 => {
                let size = if usize::from(value) == OBJECT_DATA_LEN { 0 } else { u16::from(value) };
                b[at + 1..at + 3].copy_from_slice(&size.to_le_bytes());
                1
            }
            2 => {
                b[at] = value.max(1);
                2
            }
            3 => {
                let field = pick % 6;
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][usize::from(value) % 3];
                b[at + 27 + 8 * field..at + 35 + 8 * field].copy_from_slice(&v.to_le_bytes());
                3
            }
            4 => {
                match value % 3 {
                    0 => b[at + 3] = 0x80 | (value & 0x3f), // a continuation byte first: not UTF-8
                    1 => b[at + 3..at + 27].fill(b'n'),
                    _ => b[at + 3..at + 27].fill(0),
                }
                4
            }
            5 => {
                b[4] = (MAX_OBJECTS as u8).saturating_add(1).max(value);
                5
            }
            6 => {
                b.extend(std::iter::repeat_n(value, 1 + pick % 100));
                6
            }
            _ => {
                let mut rx = ViconReceiver::new();
                rx.receive(&b, 0).unwrap();
                let back = 1 + (pick as u32 % DEFAULT_RESTART_WINDOW);
                let mut q = p;
                q.frame_number = p.frame_number.wrapping_sub(back);
                let e = rx.receive(&encode(&q), 1).unwrap_err();
                prop_assert_eq!(e.kind_index(), 7);
                prop_assert_eq!(rx.stats().errors.0[7], 1);
                return Ok(());
            }
        };
        let e = parse(&b).unwrap_err();
        prop_assert_eq!(e.kind_index(), expect, "{:?}", e);
        prop_assert_eq!(e.kind_name(), ViconParseError::KIND_NAMES[expect]);
    }
}

// ---- packet files (record.rs) ----

mod packet_files {
    use super::super::record::*;
    use super::*;

    fn sample_file(n: u32) -> (Vec<u8>, Vec<RecordedPacket>) {
        let mut file = Vec::new();
        let mut w = PacketWriter::new(&mut file).unwrap();
        let mut expect = Vec::new();
        for i in 0..n {
            // Valid packets and deliberately broken ones: both are stored as is.
            let mut bytes = encode(&packet(i + 1, &["button", "lid"]));
            if i % 3 == 2 {
                bytes.truncate(17);
            }
            let offset_ns = u64::from(i) * 10_000_000;
            w.write_packet(offset_ns, &bytes).unwrap();
            expect.push(RecordedPacket { offset_ns, bytes });
        }
        assert_eq!(w.packets(), u64::from(n));
        w.finish().unwrap();
        (file, expect)
    }

    #[test]
    fn a_packet_file_round_trips() {
        let (file, expect) = sample_file(50);
        assert_eq!(&file[..8], b"SGEVPKT\0");
        assert_eq!(&file[8..12], &1u32.to_le_bytes());
        let got: Vec<_> = PacketReader::new(&file[..])
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(got, expect);
        // An empty recording is a header only.
        let mut empty = Vec::new();
        PacketWriter::new(&mut empty).unwrap().finish().unwrap();
        assert_eq!(empty.len(), PACKET_FILE_HEADER_LEN);
        assert_eq!(PacketReader::new(&empty[..]).unwrap().count(), 0);
    }

    #[test]
    fn a_packet_file_round_trips_through_the_file_system() {
        let dir = std::env::temp_dir().join(format!("sge-vicon-pkt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rec.sgevpkt");
        let (bytes, expect) = sample_file(7);
        std::fs::write(&path, &bytes).unwrap();
        let f = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
        let got: Vec<_> = PacketReader::new(f).unwrap().map(|r| r.unwrap()).collect();
        assert_eq!(got, expect);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn broken_packet_files_say_what_is_wrong() {
        let (file, _) = sample_file(3);
        assert!(matches!(
            PacketReader::new(&file[..5]),
            Err(PacketFileError::TruncatedHeader { got: 5 })
        ));
        let mut bad = file.clone();
        bad[0] = b'X';
        let e = PacketReader::new(&bad[..]).unwrap_err();
        assert!(matches!(e, PacketFileError::BadMagic { .. }));
        assert!(e.to_string().contains("not a Vicon packet file"), "{e}");
        let mut bad = file.clone();
        bad[8] = 2;
        assert!(matches!(
            PacketReader::new(&bad[..]),
            Err(PacketFileError::UnsupportedVersion {
                found: 2,
                supported: 1
            })
        ));
        // Cut inside the last record: two good records, then the error.
        let cut = &file[..file.len() - 3];
        let got: Vec<_> = PacketReader::new(cut).unwrap().collect();
        assert_eq!(got.len(), 3);
        assert!(got[0].is_ok() && got[1].is_ok());
        match &got[2] {
            Err(PacketFileError::TruncatedRecord {
                index: 2,
                missing: 3,
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
        // Cut inside a record header.
        let first_len = PACKET_FILE_HEADER_LEN + RECORD_HEADER_LEN + 155;
        let got: Vec<_> = PacketReader::new(&file[..first_len + 4]).unwrap().collect();
        assert!(matches!(
            got[1],
            Err(PacketFileError::TruncatedRecord {
                index: 1,
                missing: 8,
                ..
            })
        ));
        // A corrupt length.
        let mut bad = file.clone();
        bad[PACKET_FILE_HEADER_LEN + 8..PACKET_FILE_HEADER_LEN + 12]
            .copy_from_slice(&u32::MAX.to_le_bytes());
        let got: Vec<_> = PacketReader::new(&bad[..]).unwrap().collect();
        assert!(matches!(
            got[0],
            Err(PacketFileError::TooLong { index: 0, .. })
        ));
        // Time going backwards.
        let mut f = Vec::new();
        let mut w = PacketWriter::new(&mut f).unwrap();
        w.write_packet(5, b"x").unwrap();
        assert!(matches!(
            w.write_packet(4, b"y"),
            Err(PacketWriteError::OffsetBackwards { .. })
        ));
        assert!(matches!(
            w.write_packet(6, &vec![0u8; 70_000]),
            Err(PacketWriteError::TooLong { len: 70_000 })
        ));
    }

    #[test]
    fn record_and_replay_over_loopback() {
        let rx = ViconUdpSource::bind(
            "127.0.0.1:0".parse().unwrap(),
            std::time::Duration::from_millis(20),
        )
        .unwrap();
        let to = rx.local_addr().unwrap();
        use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
        use std::sync::Arc;
        let (file, expect) = sample_file(20);
        // Conditions, not sleeps: the sender starts once the recorder is in
        // its loop; the recorder stops once the sender is done and every
        // datagram queued has been read (each stop check precedes one
        // receive: a datagram or a 20 ms timeout; at most 20 are queued).
        let recording = Arc::new(AtomicBool::new(false));
        let sent_all = Arc::new(AtomicBool::new(false));
        let (r, s) = (recording.clone(), sent_all.clone());
        let sender = std::thread::spawn(move || {
            let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
            let t = std::time::Instant::now();
            while !r.load(Ordering::Acquire) {
                assert!(t.elapsed().as_secs() < 30, "the recorder never started");
                std::thread::yield_now();
            }
            // Replay at 10× (20 packets, ~20 ms).
            let stats = replay(
                PacketReader::new(&file[..]).unwrap(),
                &sock,
                to,
                10.0,
                &|| false,
            )
            .unwrap();
            s.store(true, Ordering::Release);
            stats
        });
        let checks_after = AtomicU64::new(0);
        let stop = || {
            recording.store(true, Ordering::Release);
            sent_all.load(Ordering::Acquire) && checks_after.fetch_add(1, Ordering::Relaxed) > 21
        };
        let mut out = Vec::new();
        let mut w = PacketWriter::new(&mut out).unwrap();
        let stats = record(&rx, &mut w, std::time::Duration::from_secs(60), &stop).unwrap();
        w.finish().unwrap();
        let sent = sender.join().unwrap();
        assert_eq!(sent.packets, 20);
        assert!(sent.elapsed_s >= 0.015, "{sent:?}");
        assert_eq!(stats.packets, 20);
        let got: Vec<_> = PacketReader::new(&out[..])
            .unwrap()
            .map(|r| r.unwrap())
            .collect();
        for (g, e) in got.iter().zip(&expect) {
            assert_eq!(g.bytes, e.bytes);
        }
        assert_eq!(got[0].offset_ns, 0);
        // 19 gaps of 1 ms at 10× speed: at least ~15 ms in total.
        assert!(got[19].offset_ns >= 15_000_000, "{}", got[19].offset_ns);
    }
}

// ---- fault injection (faults.rs) ----

#[test]
fn every_injected_malformation_is_its_own_kind() {
    use super::faults::{malformed, Malformation};
    let good = packet(100, &["button", "lid", "slider"]);
    for m in Malformation::ALL {
        assert_eq!(Malformation::from_cli_name(m.cli_name()), Some(m));
        for variant in 0..200 {
            let mut rx = ViconReceiver::new();
            rx.receive(&encode(&good), 0).unwrap();
            let e = rx
                .receive(&malformed(m, &good, variant), 1)
                .expect_err("malformed");
            assert_eq!(
                e.kind_name(),
                m.kind_name(),
                "{m:?} variant {variant}: {e:?}"
            );
            assert_eq!(rx.stats().errors.get(m.kind_name()), Some(1));
            // The next good frame is still accepted.
            let next = packet(101, &["button"]);
            rx.receive(&encode(&next), 2).unwrap();
        }
    }
}

proptest! {
    /// A stream of arbitrary datagrams: every one is either accepted or
    /// counted as exactly one error.
    #[test]
    fn receiver_counts_add_up(
        stream in prop::collection::vec(
            prop_oneof![
                prop::collection::vec(any::<u8>(), 0..200),
                packet_strategy().prop_map(|p| encode(&p)),
            ],
            0..40,
        )
    ) {
        let mut rx = ViconReceiver::new();
        let mut ok = 0u64;
        for (i, d) in stream.iter().enumerate() {
            if rx.receive(d, i as u64 * 1_000).is_ok() {
                ok += 1;
            }
        }
        let s = rx.stats();
        prop_assert_eq!(s.datagrams, stream.len() as u64);
        prop_assert_eq!(s.accepted, ok);
        prop_assert_eq!(s.accepted + s.errors.total(), s.datagrams);
    }
}

/// Parse throughput (a figure for docs/ingest.md, not a check):
/// `cargo test -p sge-hal --release --lib -- --ignored parse_throughput --nocapture`.
#[test]
#[ignore = "a measurement; run explicitly in release"]
fn parse_throughput() {
    let b = encode(&super::faults::sample_packet(1));
    let n = 2_000_000u32;
    let start = std::time::Instant::now();
    let mut objects = 0usize;
    for i in 0..n {
        let mut d = b.clone();
        d[..4].copy_from_slice(&i.to_le_bytes());
        objects += parse(std::hint::black_box(&d)).unwrap().objects().len();
    }
    let s = start.elapsed().as_secs_f64();
    let mut rx = ViconReceiver::new();
    let start = std::time::Instant::now();
    let mut d = b.clone();
    for i in 0..n {
        d[..4].copy_from_slice(&(i + 1).to_le_bytes());
        rx.receive(std::hint::black_box(&d), u64::from(i) * 1_000_000)
            .unwrap();
    }
    let r = start.elapsed().as_secs_f64();
    eprintln!(
        "parse: {:.2} M datagrams/s ({} B, 4 objects; {:.0} ns each, {objects} objects); \
         receiver: {:.2} M datagrams/s ({:.0} ns each)",
        f64::from(n) / s / 1e6,
        b.len(),
        s / f64::from(n) * 1e9,
        f64::from(n) / r / 1e6,
        r / f64::from(n) * 1e9
    );
}
