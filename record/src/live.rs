//! Recording a live NatNet stream (`rpf mocap record`): every datagram the client reads,
//! SERVERINFO and MODELDEF included, and every frame it decodes, until enough frames, a
//! stop, or a failure; the file is finished in every case, so what was received stays
//! readable and indexed.

use std::future::Future;
use std::time::Duration;

use rpf_mocap::{Event, LiveClient};

use crate::mocap_writer::{Recorder, WriteError};

/// Why a live recording stopped early. The file was finished (or its finishing failed,
/// which [`record_live`] returns instead).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveRecordError {
    /// The client failed.
    #[error(transparent)]
    Mocap(#[from] rpf_mocap::MocapError),
    /// Nothing came for `wait`.
    #[error("no data for {wait:?}")]
    Silent {
        /// How long it waited.
        wait: Duration,
    },
    /// The recording could not be written.
    #[error("recording: {0}")]
    Write(#[from] WriteError),
}

/// Records `client`'s stream into `recorder` until `count` frames (if given), `stop`
/// resolves, nothing comes for `wait`, or the client fails; then finishes the file.
/// `on_event` sees every event as it is recorded (to print the server and the bodies).
/// Returns the frames recorded and why it stopped early, if it did; finishing the file
/// failing is the outer error.
pub async fn record_live<W: std::io::Write + std::io::Seek>(
    client: &mut LiveClient,
    mut recorder: Recorder<W>,
    count: Option<u64>,
    wait: Duration,
    stop: impl Future<Output = ()>,
    mut on_event: impl FnMut(&Event, &LiveClient),
) -> Result<(u64, Option<LiveRecordError>), WriteError> {
    tokio::pin!(stop);
    let mut frames = 0;
    let mut failed = None;
    while count.is_none_or(|n| frames < n) {
        let mut taken = Vec::new();
        let mut tap = |t, d: &[u8]| taken.push((t, d.to_vec()));
        let event = tokio::select! {
            e = tokio::time::timeout(wait, client.next_event_tapped(&mut tap)) => e,
            () = &mut stop => break,
        };
        if let Err(e) = taken.iter().try_for_each(|(t, d)| recorder.record_datagram(*t, d)) {
            failed = Some(e.into());
            break;
        }
        match event {
            Ok(Ok(event)) => {
                if let Event::Frame(f) = &event {
                    frames += 1;
                    if let Err(e) = recorder.record_frame(f) {
                        failed = Some(e.into());
                        break;
                    }
                }
                on_event(&event, client);
            }
            Ok(Err(e)) => {
                failed = Some(e.into());
                break;
            }
            Err(_) => {
                failed = Some(LiveRecordError::Silent { wait });
                break;
            }
        }
    }
    recorder.finish()?;
    Ok((frames, failed))
}
