//! Motive, as the station's NatNet client sees it: answering, with the fleet's
//! transmission, at the fleet's rate.

use std::time::Duration;

use rpf_fleet::{Fleet, Transmission};
use rpf_mocap::{LiveClient, PoseFrame};

use super::{Check, Status, body_checks};

/// Motive: answering, streaming at `rate_hz`, and every drone's rigid body as the fleet says.
pub async fn motive_checks(fleet: &Fleet, timeout: Duration, listen: Duration) -> Vec<Check> {
    let m = &fleet.mocap;
    if m.onboard() {
        return vec![Check::new(
            Status::Ok,
            "Motive",
            "none needed: the drones position themselves (source = \"onboard\")",
        )];
    }
    let config = crate::natnet_client_config(fleet);
    let server = config.session.server;
    let what = format!("Motive {server}");
    let mut client = match LiveClient::connect(config, timeout).await {
        Ok(c) => c,
        Err(e) => {
            return vec![
                Check::new(
                    Status::Fail,
                    what,
                    format!("{e}; is Motive running, streaming on, and server/local_interface right?"),
                ),
                Check::new(Status::Skip, "streaming", "Motive did not answer"),
                Check::new(Status::Skip, "rigid bodies", "Motive did not answer"),
            ];
        }
    };
    let mut out = vec![answered(&client, what, m.transmission)];
    let frames = listen_for(&mut client, timeout, listen).await;
    out.push(rate_check(&frames, m.rate_hz));
    out.extend(body_checks(fleet, frames.last()));
    out
}

/// The frames of `listen` from the first one, which may take up to `timeout` (or `listen`
/// if longer) to come; none if it does not.
async fn listen_for(client: &mut LiveClient, timeout: Duration, listen: Duration) -> Vec<PoseFrame> {
    let mut frames = Vec::new();
    let _ = tokio::time::timeout(timeout.max(listen), async {
        let first = loop {
            match client.next_frame().await {
                Ok(f) => break f,
                Err(_) => continue,
            }
        };
        let until = tokio::time::Instant::now() + listen;
        frames.push(first);
        while let Ok(Ok(f)) = tokio::time::timeout_at(until, client.next_frame()).await {
            frames.push(f);
        }
    })
    .await;
    frames
}

/// Motive's answer, failed when it streams otherwise than the fleet's `transmission` says.
fn answered(client: &LiveClient, what: String, transmission: Transmission) -> Check {
    let Some(info) = client.session().server_info() else { return Check::new(Status::Ok, what, "answered") };
    let detail = format!(
        "answered: {} {}, NatNet {}",
        info.application_name, info.server_version, info.protocol_version
    );
    let multicast = transmission == Transmission::Multicast;
    if info.connection.multicast == multicast {
        return Check::new(Status::Ok, what, detail);
    }
    let (streams, says) = if multicast { ("unicast", "multicast") } else { ("multicast", "unicast") };
    Check::new(
        Status::Fail,
        what,
        format!(
            "{detail}, but it streams {streams} and the fleet says transmission = \"{says}\": make them agree"
        ),
    )
}

/// The stream's rate against the fleet's `rate_hz`: Motive's frame numbers over its own
/// timestamps (the camera rate, whatever the network lost), and the share that arrived.
pub fn rate_check(frames: &[PoseFrame], rate_hz: f64) -> Check {
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        return Check::new(
            Status::Fail,
            "streaming",
            "no frame arrived: in Motive's Streaming pane turn Broadcast Frame Data on (and check the transmission type and multicast group)",
        );
    };
    let numbered = f64::from(last.frame_number.saturating_sub(first.frame_number));
    let span_s = last.timestamp - first.timestamp;
    if frames.len() < 3 || numbered <= 0.0 || span_s <= 0.0 {
        return Check::new(
            Status::Fail,
            "streaming",
            format!("{} frames arrived, too few to measure a rate", frames.len()),
        );
    }
    let camera_hz = numbered / span_s;
    let arrived = (frames.len() - 1) as f64 / numbered;
    let detail = format!("{camera_hz:.0} Hz, {:.0} % of frames arrived", (arrived * 100.0).min(100.0));
    if (camera_hz - rate_hz).abs() > 0.05 * rate_hz {
        Check::new(
            Status::Fail,
            "streaming",
            format!(
                "{detail}, but the fleet says rate_hz = {rate_hz}: set Motive's frame rate or [mocap] rate_hz"
            ),
        )
    } else if arrived < 0.9 {
        Check::new(
            Status::Warn,
            "streaming",
            format!("{detail}, at rate_hz = {rate_hz}: the network loses frames"),
        )
    } else {
        Check::new(Status::Ok, "streaming", format!("{detail}, as rate_hz = {rate_hz}"))
    }
}
