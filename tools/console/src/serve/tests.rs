//! The server's limits as an attacker on the same machine tries them: a
//! flood of idle connections, half a header, a body that never ends, a
//! client that goes quiet, every slot busy; and a shutdown with an event
//! stream open.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use sge_ipc::TestPrefix;

use super::*;
use crate::http::tests::{parse_reply, read_until, wait_until, Server, TOKEN};
use crate::http::Refusal;

fn limits(f: impl FnOnce(&mut Limits)) -> Limits {
    let mut l = Limits::default();
    f(&mut l);
    l
}

/// The descriptors this process has open.
fn open_fds() -> usize {
    std::fs::read_dir("/proc/self/fd").map_or(0, Iterator::count)
}

/// A GET of `path` with the token on a new connection; the time it took
/// and the answer.
fn timed_get(server: &Server, path: &str) -> (Duration, u16) {
    let start = Instant::now();
    let r = server.raw(
        "GET",
        path,
        &[
            format!("Host: {}", server.host()),
            format!("Authorization: Bearer {TOKEN}"),
        ],
        b"",
    );
    (start.elapsed(), r.status)
}

/// Reads until the peer closes (10 s at most); how long it took.
fn time_to_close(s: &mut TcpStream) -> Duration {
    let start = Instant::now();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return start.elapsed(),
            Ok(_) => {}
        }
    }
}

/// An SSE stream opened with the token; the stream after its snapshot.
fn open_events(server: &Server) -> TcpStream {
    let mut s = TcpStream::connect(server.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    write!(
        s,
        "GET /api/events HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\n\r\n",
        server.host()
    )
    .unwrap();
    let mut text = String::new();
    assert!(
        read_until(&mut s, &mut text, "\"type\":\"snapshot\""),
        "{text}"
    );
    s
}

#[test]
fn two_thousand_idle_connections_do_not_keep_a_fresh_request_out() {
    let t = TestPrefix::new();
    let cap = 64;
    let server = Server::start_with(
        t.prefix().as_str(),
        None,
        limits(|l| l.max_connections = cap),
        None,
    );
    // 2,000, or fewer when this process may not open that many (both ends
    // of every connection live in this process).
    let files = crate::open_files_limit().unwrap_or(1024) as usize;
    let n = 2000.min(files.saturating_sub(cap + 300));
    assert!(
        n > 4 * cap,
        "the file limit {files} is too low for this test"
    );
    let before = open_fds();
    let idle: Vec<TcpStream> = (0..n)
        .map(|_| TcpStream::connect(server.addr).unwrap())
        .collect();
    let c = &server.counters.connections;
    let seen = || c.accepted.load(Ordering::Relaxed) + c.refused_full.load(Ordering::Relaxed);
    assert!(wait_until(|| seen() >= n as u64), "saw {} of {n}", seen());
    let (took, status) = timed_get(&server, "/api/box");
    assert_eq!(status, 200);
    assert!(took < Duration::from_secs(1), "{took:?}");
    eprintln!("serve test: with {n} idle connections open (cap {cap}), a fresh GET /api/box took {took:?}");
    // The server holds at most the cap: the older idle ones made room.
    assert!(c.evicted.load(Ordering::Relaxed) >= (n + 1 - cap) as u64);
    let server_side = || open_fds().saturating_sub(before + n);
    assert!(
        wait_until(|| server_side() <= cap + 8),
        "the server holds {} descriptors",
        server_side()
    );
    drop(idle);
}

#[test]
fn half_a_header_is_closed_after_the_header_timeout() {
    let t = TestPrefix::new();
    let timeout = Duration::from_millis(800);
    let server = Server::start_with(
        t.prefix().as_str(),
        None,
        limits(|l| l.header_timeout = timeout),
        None,
    );
    let mut s = TcpStream::connect(server.addr).unwrap();
    write!(
        s,
        "GET /api/box HTTP/1.1\r\nHost: {}\r\nX-Slow: ",
        server.host()
    )
    .unwrap();
    let took = time_to_close(&mut s);
    assert!(took >= timeout - TIMER_SLACK, "{took:?}");
    assert!(took < timeout + Duration::from_secs(2), "{took:?}");
    let c = &server.counters.connections;
    assert!(wait_until(|| c.header_timeouts.load(Ordering::Relaxed) == 1));
    // An idle keep-alive connection: its next head is late too.
    let mut s = TcpStream::connect(server.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(
        s,
        "GET /console.css HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\n\r\n",
        server.host()
    )
    .unwrap();
    let mut text = String::new();
    assert!(read_until(&mut s, &mut text, "body {"), "{text}");
    let took = time_to_close(&mut s);
    assert!(took < timeout + Duration::from_secs(2), "{took:?}");
    assert!(wait_until(|| c.header_timeouts.load(Ordering::Relaxed) == 2));
}

#[test]
fn a_body_that_does_not_come_is_refused_after_the_body_timeout() {
    let t = TestPrefix::new();
    let server = Server::start_with(
        t.prefix().as_str(),
        None,
        limits(|l| l.body_timeout = Duration::from_millis(500)),
        None,
    );
    let mut s = TcpStream::connect(server.addr).unwrap();
    write!(
        s,
        "POST /api/say HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\n\
         Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"text\":",
        server.host()
    )
    .unwrap();
    let start = Instant::now();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = vec![0u8; 4096];
    let n = s.read(&mut buf).unwrap();
    let r = parse_reply(&buf[..n]);
    assert_eq!(r.status, 408, "{}", r.body);
    assert!(start.elapsed() < Duration::from_secs(3));
    assert_eq!(server.counters.refused(Refusal::BodyTimeout), 1);
    // The body limit: --max-body below the route's own.
    let small = Server::start_with(t.prefix().as_str(), None, limits(|l| l.max_body = 10), None);
    let r = small.raw(
        "POST",
        "/api/say",
        &[
            format!("Host: {}", small.host()),
            format!("Authorization: Bearer {TOKEN}"),
            "Content-Type: application/json".into(),
        ],
        br#"{"text":"Good job"}"#,
    );
    assert_eq!(r.status, 413, "{}", r.body);
}

#[test]
fn a_connection_on_which_nothing_moves_is_closed_after_the_idle_timeout() {
    let t = TestPrefix::new();
    let idle = Duration::from_millis(600);
    let server = Server::start_with(
        t.prefix().as_str(),
        None,
        limits(|l| {
            l.idle_timeout = idle;
            l.header_timeout = Duration::from_secs(30);
        }),
        None,
    );
    let mut s = TcpStream::connect(server.addr).unwrap();
    let took = time_to_close(&mut s);
    assert!(
        took >= idle - TIMER_SLACK && took < idle + Duration::from_secs(2),
        "{took:?}"
    );
    let c = &server.counters.connections;
    assert!(wait_until(|| c.idle_timeouts.load(Ordering::Relaxed) == 1));
    // An event stream's keep-alive comments keep it open past the idle timeout.
    let mut events = open_events(&server);
    let mut text = String::new();
    let until = Instant::now() + 3 * idle;
    let mut buf = [0u8; 1024];
    while Instant::now() < until {
        match events.read(&mut buf) {
            Ok(0) => panic!("the event stream was closed: {text}"),
            Ok(n) => text.push_str(&String::from_utf8_lossy(&buf[..n])),
            Err(_) => {}
        }
    }
    assert_eq!(c.idle_timeouts.load(Ordering::Relaxed), 1);
}

#[test]
fn when_every_slot_is_busy_a_new_connection_is_closed_at_once_and_counted() {
    let t = TestPrefix::new();
    let server = Server::start_with(
        t.prefix().as_str(),
        None,
        limits(|l| l.max_connections = 2),
        None,
    );
    let _a = open_events(&server);
    let _b = open_events(&server);
    let mut third = TcpStream::connect(server.addr).unwrap();
    let took = time_to_close(&mut third);
    assert!(took < Duration::from_secs(1), "{took:?}");
    let c = &server.counters.connections;
    assert!(wait_until(|| c.refused_full.load(Ordering::Relaxed) == 1));
    assert_eq!(
        c.evicted.load(Ordering::Relaxed),
        0,
        "streams are never evicted"
    );
}

#[test]
fn shutdown_ends_the_event_streams_and_the_server_at_once() {
    let t = TestPrefix::new();
    let mut server = Server::start(t.prefix().as_str(), None);
    let mut events = open_events(&server);
    let start = Instant::now();
    server.app().shutdown();
    let closed = time_to_close(&mut events);
    assert!(closed < Duration::from_secs(1), "{closed:?}");
    let thread = server.thread.take().unwrap();
    assert!(wait_until(|| thread.is_finished()));
    assert!(start.elapsed() < SHUTDOWN_GRACE + Duration::from_secs(1));
    // Ended on its own, not dropped at the grace's end.
    let c = &server.counters.connections;
    assert_eq!(c.dropped_at_shutdown.load(Ordering::Relaxed), 0);
    thread.join().unwrap();
    // Nothing listens any more.
    assert!(TcpStream::connect(server.addr).is_err());
}
