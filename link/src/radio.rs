//! The real-radio side that crazyflie-lib does not provide: a TOC cache on disk, and
//! packed external-pose broadcasts through a Crazyradio's no-ack send.

use std::io;
use std::path::{Path, PathBuf};

use crazyflie_lib::TocCache;
use crazyflie_lib::crazyflie_link::LinkContext;
use crazyflie_lib::crazyflie_link::crazyradio::{self, Channel, SharedCrazyradio};

use crate::codec::{PackedPose, Uplink};

/// The nRF's broadcast pipe address (pipe 1, `0xFFE7E7E7E7`); never acknowledged, and
/// received by every drone on the channel.
pub const BROADCAST_ADDRESS: [u8; 5] = [0xFF, 0xE7, 0xE7, 0xE7, 0xE7];

/// TOCs cached as files in a directory, one per TOC key (a version byte and the TOC's
/// CRC), so a reconnect skips the seconds-long download. Cache failures are logged and
/// fall back to downloading: a cache never stops a connection.
#[derive(Clone, Debug)]
pub struct FileTocCache {
    dir: PathBuf,
}

impl FileTocCache {
    /// A cache in `dir`, created if missing.
    pub fn new(dir: impl Into<PathBuf>) -> io::Result<Self> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir)?;
        Ok(Self { dir })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &[u8]) -> PathBuf {
        let name: String = key.iter().map(|b| format!("{b:02x}")).collect();
        self.dir.join(format!("toc-{name}.json"))
    }
}

impl TocCache for FileTocCache {
    fn get_toc(&self, key: &[u8]) -> Option<String> {
        std::fs::read_to_string(self.path(key)).ok()
    }

    fn store_toc(&self, key: &[u8], toc: &str) {
        let path = self.path(key);
        // Write then rename, so a crash never leaves half a TOC to be trusted next time; the
        // temporary name is this store's own, since drones of one fleet share their TOC and
        // connect at once (one's rename would otherwise take the other's file away).
        static STORES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = STORES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_extension(format!("json.{}-{n}.tmp", std::process::id()));
        if let Err(error) = std::fs::write(&tmp, toc).and_then(|()| std::fs::rename(&tmp, &path)) {
            tracing::warn!(%error, path = %path.display(), "could not cache a TOC");
        }
    }
}

/// Why a broadcast could not be sent.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BroadcastError {
    /// The radio index does not name an attached Crazyradio.
    #[error("no Crazyradio found at index {radio} (looked for USB 1915:7777): {source}")]
    NoRadio {
        /// Radio index.
        radio: usize,
        /// What crazyflie-link said.
        source: crazyflie_lib::crazyflie_link::Error,
    },
    /// libusb could not start (no USB bus, no permission).
    #[error(
        "radio {radio}: USB unavailable, so no Crazyradio can be found (looked for USB 1915:7777): {reason}; {hint}",
        hint = crate::client::usb::USB_HINT
    )]
    Usb {
        /// Radio index.
        radio: usize,
        /// What libusb reported, or the USB layer's panic.
        reason: String,
    },
    /// The channel is outside 0..=125.
    #[error("radio channel {channel} is outside 0..=125")]
    Channel {
        /// The channel.
        channel: u8,
    },
    /// The radio refused the packet (unplugged, USB error).
    #[error("radio {radio}: {source}")]
    Radio {
        /// Radio index.
        radio: usize,
        /// What crazyradio said.
        source: crazyradio::Error,
    },
}

/// Sends packed external poses to every drone on one radio channel, two poses per packet.
pub struct PoseBroadcaster {
    radio: SharedCrazyradio,
    radio_index: usize,
    channel: Channel,
    packet: Vec<u8>,
}

impl PoseBroadcaster {
    /// Shares radio `radio_index` of `context` (the one the drones' links use) on `channel`.
    pub async fn new(context: &LinkContext, radio_index: usize, channel: u8) -> Result<Self, BroadcastError> {
        let channel_number = channel;
        let channel =
            Channel::from_number(channel).map_err(|_| BroadcastError::Channel { channel: channel_number })?;
        // As in `DroneLink::connect_uri`: crazyflie-link panics when libusb cannot start.
        let radio = crate::client::usb::quietly(context.get_radio(radio_index))
            .await
            .map_err(|reason| BroadcastError::Usb { radio: radio_index, reason })?
            .map_err(|source| BroadcastError::NoRadio { radio: radio_index, source })?;
        Ok(Self { radio, radio_index, channel, packet: Vec::with_capacity(crate::codec::MAX_PACKET) })
    }

    /// Broadcasts `poses` (drone id = last address byte), two per packet, the last packet
    /// holding only the poses left. Unacknowledged: a lost packet is simply lost, the next
    /// mocap frame replaces it.
    pub async fn send(&mut self, poses: &[PackedPose]) -> Result<(), BroadcastError> {
        for pair in poses.chunks(2) {
            encode_pose_pair(pair, &mut self.packet);
            self.radio
                .send_packet_no_ack_async(self.channel, BROADCAST_ADDRESS, self.packet.clone())
                .await
                .map_err(|source| BroadcastError::Radio { radio: self.radio_index, source })?;
        }
        Ok(())
    }
}

/// Encodes up to two poses as one packed-pose packet into `out` (cleared first); the
/// broadcaster calls it for each pair of a frame's poses.
pub fn encode_pose_pair(pair: &[PackedPose], out: &mut Vec<u8>) {
    out.clear();
    let items = heapless::Vec::from_slice(&pair[..pair.len().min(2)]).unwrap_or_default();
    Uplink::PackedPoses(items).encode(out);
}

/// Lists the Crazyflies the attached radios hear on `address` (crazyflie-link scans radio 0
/// on every channel, and USB-attached drones).
///
/// `Err(Usb)` when libusb cannot start, which crazyflie-link reports by panicking.
pub async fn scan(context: &LinkContext, address: [u8; 5]) -> Result<Vec<String>, ScanError> {
    crate::client::usb::quietly(context.scan(address))
        .await
        .map_err(|_| ScanError::Usb)?
        .map_err(ScanError::Link)
}

/// Why a scan failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScanError {
    /// libusb could not start (no USB bus, no permission).
    #[error("USB unavailable, so no Crazyradio can be found (looked for USB 1915:7777)")]
    Usb,
    /// crazyflie-link failed (e.g. no Crazyradio: `Crazyradio not found`).
    #[error("scan failed: {0}")]
    Link(crazyflie_lib::crazyflie_link::Error),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_go_out_two_per_packet_with_a_short_last_packet() {
        let pose = |id| PackedPose { id, position_m: [1.0, 2.0, 0.5], quat_xyzw: [0.0, 0.0, 0.0, 1.0] };
        let poses = [pose(1), pose(2), pose(3)];
        let packets: Vec<Vec<u8>> = poses
            .chunks(2)
            .map(|pair| {
                let mut out = vec![0xAA];
                encode_pose_pair(pair, &mut out);
                out
            })
            .collect();
        assert_eq!(packets.len(), 2);
        assert_eq!(packets[0].len(), 2 + 2 * 11);
        assert_eq!(packets[1], [0x6D, 0x09, 3, 0xE8, 0x03, 0xD0, 0x07, 0xF4, 0x01, 0, 0, 0, 0xC0]);
    }

    #[test]
    fn a_cached_toc_survives_a_new_cache_on_the_same_directory() {
        let dir = tempfile::tempdir().expect("temp dir");
        let cache = FileTocCache::new(dir.path().join("tocs")).expect("cache");
        assert_eq!(cache.get_toc(&[1, 2, 3]), None);
        cache.store_toc(&[1, 2, 3], "{\"pm.vbat\":[0,7]}");
        let again = FileTocCache::new(dir.path().join("tocs")).expect("cache");
        assert_eq!(again.get_toc(&[1, 2, 3]).as_deref(), Some("{\"pm.vbat\":[0,7]}"));
        assert_eq!(again.get_toc(&[1, 2, 4]), None, "another CRC is another TOC");
    }
}
