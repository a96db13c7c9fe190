//! A crazyflie-link `Connection` whose far end is a driver task joined to it by channels:
//! packets up, packets down, and the link's status. The UDP link ([`crate::udp`]) and
//! rpf-sim's loopback radio both are such a driver; this is their one `ConnectionTrait`.

use async_trait::async_trait;
use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

/// The driver's ends: what crazyflie-lib sends, where to deliver what arrives, and where to
/// say the link is up or lost (with the reason, which crazyflie-lib reports).
#[derive(Debug)]
pub struct DriverEnds {
    /// Packets from crazyflie-lib, header first; closed when the connection is dropped.
    pub up: mpsc::UnboundedReceiver<Vec<u8>>,
    /// Packets for crazyflie-lib.
    pub down: mpsc::UnboundedSender<Packet>,
    /// The link's status; `Disconnected(reason)` ends it.
    pub status: watch::Sender<ConnectionStatus>,
}

/// The connection's ends, to be completed by [`ChannelConnection::new`] once the driver runs.
#[derive(Debug)]
pub struct ConnectionEnds {
    up: mpsc::UnboundedSender<Vec<u8>>,
    down: mpsc::UnboundedReceiver<Packet>,
    status: watch::Receiver<ConnectionStatus>,
}

impl ConnectionEnds {
    /// The link's status as the driver last set it.
    pub fn status(&self) -> watch::Receiver<ConnectionStatus> {
        self.status.clone()
    }
}

/// A pair of joined ends, the status starting as `initial`.
pub fn channels(initial: ConnectionStatus) -> (DriverEnds, ConnectionEnds) {
    let (up_tx, up_rx) = mpsc::unbounded_channel();
    let (down_tx, down_rx) = mpsc::unbounded_channel();
    let (status_tx, status_rx) = watch::channel(initial);
    (
        DriverEnds { up: up_rx, down: down_tx, status: status_tx },
        ConnectionEnds { up: up_tx, down: down_rx, status: status_rx },
    )
}

/// Statistics on demand, from whatever the driver shares.
pub type StatisticsFn = Box<dyn Fn() -> RadioLinkStatistics + Send + Sync>;

/// The `ConnectionTrait` over [`ConnectionEnds`]: closing aborts the driver task.
pub struct ChannelConnection {
    up: mpsc::UnboundedSender<Vec<u8>>,
    down: tokio::sync::Mutex<mpsc::UnboundedReceiver<Packet>>,
    status: watch::Receiver<ConnectionStatus>,
    statistics: StatisticsFn,
    task: tokio::sync::Mutex<Option<JoinHandle<()>>>,
}

impl ChannelConnection {
    /// The connection of `ends`, whose driver is `task`.
    pub fn new(ends: ConnectionEnds, task: JoinHandle<()>, statistics: StatisticsFn) -> Self {
        Self {
            up: ends.up,
            down: tokio::sync::Mutex::new(ends.down),
            status: ends.status,
            statistics,
            task: tokio::sync::Mutex::new(Some(task)),
        }
    }

    fn reason(&self) -> Option<String> {
        match &*self.status.borrow() {
            ConnectionStatus::Disconnected(reason) => Some(reason.clone()),
            _ => None,
        }
    }
}

#[async_trait]
impl ConnectionTrait for ChannelConnection {
    async fn wait_close(&self) -> String {
        self.wait_disconnect().await;
        // No reason recorded: the driver was stopped by `close`.
        self.reason().unwrap_or_else(|| "closed by the host".to_owned())
    }

    async fn close(&self) {
        if let Some(task) = self.task.lock().await.take() {
            task.abort();
            let _ = task.await;
        }
    }

    async fn status(&self) -> ConnectionStatus {
        self.status.borrow().clone()
    }

    async fn wait_disconnect(&self) {
        let mut status = self.status.clone();
        // An error means the driver is gone, which is a disconnection too.
        let _ = status.wait_for(|s| matches!(s, ConnectionStatus::Disconnected(_))).await;
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        if self.reason().is_some() {
            return Err(crazyflie_link::Error::Timeout);
        }
        self.up.send(Vec::from(packet)).map_err(|_| crazyflie_link::Error::Timeout)
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let mut rx = self.down.lock().await;
        rx.recv().await.ok_or(crazyflie_link::Error::Timeout)
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        Some((self.statistics)())
    }
}
