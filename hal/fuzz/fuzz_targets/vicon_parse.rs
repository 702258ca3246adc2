//! Arbitrary bytes into the Vicon parser, a stateful receiver and the
//! packet-file reader: none may panic, and the receiver's counts add up.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sge_hal::vicon::record::PacketReader;
use sge_hal::vicon::{encode, parse, ViconReceiver};

fuzz_target!(|data: &[u8]| {
    // The pure parser: a valid packet re-encodes to the same bytes.
    if let Ok(p) = parse(data) {
        assert_eq!(encode(&p), data);
    }
    // The receiver, fed the input whole and split into datagrams at every
    // 0xA5 byte (so one input exercises frame order across datagrams).
    let mut rx = ViconReceiver::new();
    let _ = rx.receive(data, 0);
    for (i, d) in data.split(|b| *b == 0xA5).enumerate() {
        let _ = rx.receive(d, i as u64 * 10_000_000);
    }
    let s = rx.stats();
    assert_eq!(s.accepted + s.errors.total(), s.datagrams);
    // The packet-file reader on the same bytes.
    if let Ok(r) = PacketReader::new(data) {
        for rec in r {
            if rec.is_err() {
                break;
            }
        }
    }
});
