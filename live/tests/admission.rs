//! The live view's front against real sockets (docs/live.md, "Who may connect"): the
//! operator's tools connect, a web page's Origin and a rebinding Host are refused with 403,
//! each refusal is counted, and the Foxglove server behind the front sits on a port
//! browsers refuse.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use rpf_live::Live;
use rpf_live::admission::FOXGLOVE_ORIGINS;
use rpf_station::Fleet;
use tungstenite::client::IntoClientRequest;

const FLEET: &str = r#"
[mocap]
server = "192.168.1.10"
[[radio]]
dongle = 0
channel = 80
[arena]
min = [-2.0, -2.0]
max = [2.0, 2.0]
ceiling = 2.0
[planner]
method = "apf"
[[drone]]
name = "cf1"
uri = "radio://0/80/2M/E7E7E7E701"
start = [-1.0, 0.0]
goal = [1.0, 0.0]
"#;

/// An upgrade to `addr` with `host` and `origin`: the HTTP status the server answers.
fn upgrade(addr: SocketAddr, host: &str, origin: Option<&str>) -> u16 {
    let mut request = format!("ws://{addr}/").into_client_request().unwrap();
    let headers = request.headers_mut();
    headers.insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    headers.insert("Host", host.parse().unwrap());
    if let Some(o) = origin {
        headers.insert("Origin", o.parse().unwrap());
    }
    let stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    match tungstenite::client(request, stream) {
        Ok((mut ws, response)) => {
            // The Foxglove server answers: its first message is serverInfo.
            let first = ws.read().unwrap();
            assert!(first.to_text().unwrap().contains("\"op\":\"serverInfo\""), "{first:?}");
            response.status().as_u16()
        }
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(response))) => {
            let body = response.body().as_deref().map(String::from_utf8_lossy).unwrap_or_default();
            assert!(!body.is_empty(), "a refusal says why");
            response.status().as_u16()
        }
        Err(e) => panic!("{host} {origin:?}: {e}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foreign_origins_and_hosts_are_refused_and_the_operators_tools_connect() {
    let fleet = Fleet::from_toml(FLEET, "fleet.toml").unwrap();
    let mut live = Live::new(&fleet).unwrap();
    let (serving, _requests) = live.serve("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
    let addr = serving.addr;
    let port = addr.port();
    let statuses = tokio::task::spawn_blocking(move || {
        let own = format!("127.0.0.1:{port}");
        let mut s = vec![
            // The shipped clients and scripts: no Origin.
            ("no origin", upgrade(addr, &own, None), 101),
            ("localhost", upgrade(addr, &format!("localhost:{port}"), None), 101),
        ];
        for origin in FOXGLOVE_ORIGINS {
            s.push((origin, upgrade(addr, &own, Some(origin)), 101));
        }
        // A web page in the operator's browser, and DNS rebinding.
        s.push(("evil origin", upgrade(addr, &own, Some("http://evil.example")), 403));
        s.push(("rebinding", upgrade(addr, &format!("evil.example:{port}"), None), 403));
        s.push((
            "rebinding from the page",
            upgrade(addr, &format!("evil.example:{port}"), Some(&format!("http://evil.example:{port}"))),
            403,
        ));
        s
    })
    .await
    .unwrap();
    for (what, got, want) in statuses {
        assert_eq!(got, want, "{what}");
    }
    assert_eq!(live.refused_connections(), 3);
    // Behind the front, the SDK's server listens on loopback, on a port browsers refuse.
    let (internal, blocked) = serving.internal;
    assert!(internal.ip().is_loopback(), "{internal}");
    assert!(blocked, "the machine had all 18 blocked ports in use? {internal}");
    assert_ne!(internal.port(), port);
    live.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_or_oversized_head_is_cut_off() {
    let fleet = Fleet::from_toml(FLEET, "fleet.toml").unwrap();
    let mut live = Live::new(&fleet).unwrap();
    let (serving, _requests) = live.serve("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
    let addr = serving.addr;
    let answers = tokio::task::spawn_blocking(move || {
        // 16 KiB of headers that never end: 431 once the front has read 8 KiB.
        let mut big = TcpStream::connect(addr).unwrap();
        big.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut head = format!("GET / HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n", addr.port());
        head += &"X-Pad: 0123456789abcdef0123456789abcdef\r\n".repeat(400);
        let _ = big.write_all(head.as_bytes());
        let mut answer = String::new();
        let _ = big.read_to_string(&mut answer);
        // A connection that sends nothing is closed after the head timeout, unanswered.
        let mut silent = TcpStream::connect(addr).unwrap();
        silent.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut buf = [0u8; 16];
        let n = silent.read(&mut buf).unwrap_or(usize::MAX);
        (answer, n)
    })
    .await
    .unwrap();
    assert!(answers.0.starts_with("HTTP/1.1 431"), "{:?}", answers.0);
    assert_eq!(answers.1, 0, "the silent connection is closed");
    assert_eq!(live.refused_connections(), 2);
    live.stop();
}
