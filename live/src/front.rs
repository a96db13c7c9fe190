//! The live view's TCP front: it owns the public port, reads each connection's request head
//! (at most [`MAX_HEAD`] bytes within [`HEAD_TIMEOUT`]), judges it ([`Admission`]), and
//! either answers `403 Forbidden` and closes, or splices the connection, bytes read
//! included, to the Foxglove server on an internal loopback port.
//!
//! Why a front: the `foxglove` SDK (0.30) binds its own listener and does the WebSocket
//! handshake itself; its handshake callback looks only at the subprotocol
//! (`foxglove/src/websocket/handshake.rs`), and nothing lets a caller see a request's
//! headers or hand it an accepted stream. So the check sits before it, in some hundred
//! lines, and the SDK is unchanged.
//!
//! Why the internal port is a "bad port": a page that found the SDK's own port could skip
//! the front. Browsers refuse every connection, WebSockets included, to the ports the
//! Fetch standard blocks (<https://fetch.spec.whatwg.org/#port-blocking>; Chrome's
//! `net::ERR_UNSAFE_PORT`, Firefox's `network.security.ports.banned`), so the SDK is bound
//! to the first free one of [`INTERNAL_PORTS`] on 127.0.0.1: unreachable from any page,
//! whatever it scans. Only when all are taken does it fall back to a free port, with a
//! warning. Other processes of the machine can reach it, as they can reach the front.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

use crate::admission::{Admission, HeadVerdict, UpgradeRefusal};

/// The longest request head read, bytes (a browser's upgrade is under 1 KiB).
pub const MAX_HEAD: usize = 8 * 1024;
/// How long a connection may take to send its request head.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
/// Connections whose head is still awaited at once; more are closed at once.
const MAX_PENDING: usize = 32;
/// Refusals logged one by one; after these, one line per hundred.
const LOGGED_REFUSALS: u64 = 10;

/// Ports at or above 1024 that browsers never connect to (the Fetch standard's bad ports),
/// least likely in use first: where the SDK's server listens behind the front.
pub const INTERNAL_PORTS: [u16; 18] = [
    10080, 6679, 6566, 6697, 6665, 6666, 6667, 6668, 6669, 4045, 3659, 1719, 1720, 1723, 5060, 5061, 2049,
    6000,
];

/// The running front. Dropping it stops accepting and cuts every connection it carries.
#[derive(Debug)]
pub(crate) struct Front {
    task: tokio::task::JoinHandle<()>,
    refused: Arc<AtomicU64>,
}

impl Drop for Front {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Front {
    /// Upgrades refused so far.
    pub(crate) fn refused(&self) -> u64 {
        self.refused.load(Ordering::Relaxed)
    }
}

/// Starts the front on `listener`, forwarding what it admits to `backend`.
pub(crate) fn start(listener: TcpListener, backend: SocketAddr, admission: Admission) -> Front {
    let refused = Arc::new(AtomicU64::new(0));
    let task = tokio::spawn(accept(listener, backend, Arc::new(admission), refused.clone()));
    Front { task, refused }
}

async fn accept(
    listener: TcpListener,
    backend: SocketAddr,
    admission: Arc<Admission>,
    refused: Arc<AtomicU64>,
) {
    let pending = Arc::new(Semaphore::new(MAX_PENDING));
    let mut connections = JoinSet::new();
    loop {
        tokio::select! {
            accepted = listener.accept() => {
                let Ok((stream, peer)) = accepted else { continue };
                // Past the bound, the newest connection waits for nobody: closed at once.
                let Ok(permit) = pending.clone().try_acquire_owned() else {
                    note(&refused, peer, &UpgradeRefusal::Busy);
                    continue;
                };
                let (admission, refused) = (admission.clone(), refused.clone());
                connections.spawn(async move {
                    let head = tokio::time::timeout(HEAD_TIMEOUT, read_head(&stream, &admission)).await;
                    drop(permit);
                    let verdict = head.unwrap_or(Err(UpgradeRefusal::Timeout));
                    handle(stream, peer, verdict, backend, &refused).await;
                });
            }
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
        }
    }
}

/// Reads until the head is complete and judged; the bytes read, to forward.
async fn read_head(stream: &TcpStream, admission: &Admission) -> Result<Vec<u8>, UpgradeRefusal> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        stream.readable().await.map_err(|_| UpgradeRefusal::Malformed)?;
        let n = match stream.try_read(&mut chunk) {
            Ok(0) => return Err(UpgradeRefusal::Malformed),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
            Err(_) => return Err(UpgradeRefusal::Malformed),
        };
        buf.extend_from_slice(&chunk[..n]);
        match admission.check(&buf) {
            HeadVerdict::Admit => return Ok(buf),
            HeadVerdict::Refuse(why) => return Err(why),
            HeadVerdict::Partial if buf.len() >= MAX_HEAD => return Err(UpgradeRefusal::TooLarge),
            HeadVerdict::Partial => {}
        }
    }
}

async fn handle(
    mut client: TcpStream,
    peer: SocketAddr,
    verdict: Result<Vec<u8>, UpgradeRefusal>,
    backend: SocketAddr,
    refused: &AtomicU64,
) {
    let head = match verdict {
        Ok(head) => head,
        Err(why) => {
            note(refused, peer, &why);
            let (status, text) = match why {
                UpgradeRefusal::Origin(_) | UpgradeRefusal::Host(_) => ("403 Forbidden", why.to_string()),
                UpgradeRefusal::TooLarge => ("431 Request Header Fields Too Large", why.to_string()),
                _ => ("400 Bad Request", why.to_string()),
            };
            if !matches!(why, UpgradeRefusal::Timeout) {
                let answer = format!(
                    "HTTP/1.1 {status}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{text}\n",
                    text.len() + 1
                );
                let _ = tokio::time::timeout(HEAD_TIMEOUT, client.write_all(answer.as_bytes())).await;
                let _ = client.shutdown().await;
            }
            return;
        }
    };
    let Ok(mut server) = TcpStream::connect(backend).await else { return };
    let _ = client.set_nodelay(true);
    let _ = server.set_nodelay(true);
    if server.write_all(&head).await.is_err() {
        return;
    }
    let _ = tokio::io::copy_bidirectional(&mut client, &mut server).await;
}

/// Counts a refusal and logs it: each of the first ones, then one line per hundred, so a
/// page that retries in a loop cannot flood the log.
fn note(refused: &AtomicU64, peer: SocketAddr, why: &UpgradeRefusal) {
    let n = refused.fetch_add(1, Ordering::Relaxed) + 1;
    if n <= LOGGED_REFUSALS || n.is_multiple_of(100) {
        tracing::warn!("live view: refused a connection from {peer}: {why} ({n} refused so far)");
    }
}
