//! Packed external-pose broadcasts, one task per broadcasting Crazyradio: the station
//! collects a frame's poses for the radio's drones and hands the whole set over a watch
//! channel (the latest frame wins), the task sends it two poses per packet, unacknowledged.

use rpf_link::codec::PackedPose;
use rpf_link::radio::{PoseBroadcaster, encode_pose_pair};
use rpf_station::Forward;
use tokio::sync::watch;

use super::record::{RecordItem, RecordTx};

/// The station's side: this frame's poses for one radio.
pub struct RadioPoses {
    tx: watch::Sender<Vec<PackedPose>>,
    frame: Vec<PackedPose>,
}

impl RadioPoses {
    /// Poses for the task behind `tx`.
    pub fn new(tx: watch::Sender<Vec<PackedPose>>) -> Self {
        RadioPoses { tx, frame: Vec::with_capacity(16) }
    }

    /// Adds drone `id`'s pose (the last byte of its address) to this frame's broadcast.
    pub fn push(&mut self, id: u8, f: &Forward) {
        let (position_m, quat_xyzw) = rpf_station::pose_conversions::crtp_pose(f);
        self.frame.push(PackedPose { id, position_m, quat_xyzw });
    }

    /// Hands this frame's poses to the radio task, replacing any it has not sent yet.
    pub fn flush(&mut self) {
        if self.frame.is_empty() {
            return;
        }
        let frame = &mut self.frame;
        self.tx.send_modify(|v| {
            v.clear();
            v.append(frame);
        });
    }
}

/// Starts the broadcast task of radio `radio`.
pub fn spawn(
    mut broadcaster: PoseBroadcaster,
    radio: usize,
    records: Option<RecordTx>,
) -> (watch::Sender<Vec<PackedPose>>, tokio::task::JoinHandle<()>) {
    let (tx, mut rx) = watch::channel(Vec::new());
    let join = tokio::spawn(async move {
        let mut poses = Vec::with_capacity(16);
        let mut packet = Vec::with_capacity(32);
        let mut failing = false;
        while rx.changed().await.is_ok() {
            poses.clear();
            poses.extend_from_slice(&rx.borrow_and_update());
            if let Some(r) = &records {
                for pair in poses.chunks(2) {
                    encode_pose_pair(pair, &mut packet);
                    r.send(RecordItem::Broadcast { radio, bytes: packet.clone() });
                }
            }
            match broadcaster.send(&poses).await {
                Ok(()) => failing = false,
                Err(e) if !failing => {
                    failing = true;
                    tracing::warn!("pose broadcast: {e}");
                }
                Err(_) => {}
            }
        }
    });
    (tx, join)
}
