//! Each enabled drone reached through crazyflie-lib, as the flight would reach it.

use std::sync::Arc;
use std::time::Duration;

use crazyflie_lib::NoTocCache;
use crazyflie_lib::crazyflie_link::LinkContext;
use rpf_fleet::{DroneUri, Fleet};
use rpf_link::client::usb::{RadioPresent, UsbUnavailable};
use rpf_link::client::{DroneLink, Timeouts};
use rpf_link::radio::FileTocCache;

use super::{Check, Status};

/// Each enabled drone connected (concurrently) and its firmware read; radio drones whose
/// radio failed ([`super::radio_checks`]) are skipped.
pub async fn drone_checks(
    fleet: &Fleet,
    present: Option<&Result<Vec<RadioPresent>, UsbUnavailable>>,
    cache: Option<FileTocCache>,
    timeout: Duration,
) -> Vec<Check> {
    let context = Arc::new(LinkContext::new());
    let timeouts = Timeouts { connect: timeout, ..Timeouts::default() };
    let mut tasks = tokio::task::JoinSet::new();
    let mut out: Vec<(usize, Check)> = Vec::new();
    for (i, d) in fleet.enabled().enumerate() {
        let what = format!("{} {}", d.name, d.uri);
        if let DroneUri::Radio(u) = &d.uri {
            let usable = match present {
                Some(Ok(p)) => p.iter().any(|p| p.index == usize::from(u.dongle) && p.access.is_ok()),
                _ => false,
            };
            if !usable {
                out.push((
                    i,
                    Check::new(Status::Skip, what, format!("radio {} is not usable (above)", u.dongle)),
                ));
                continue;
            }
        }
        let (uri, context, cache) = (d.uri.clone(), context.clone(), cache.clone());
        tasks.spawn(async move { (i, drone_check(what, uri, &context, cache, timeouts).await) });
    }
    while let Some(done) = tasks.join_next().await {
        match done {
            Ok(c) => out.push(c),
            Err(e) => {
                out.push((usize::MAX, Check::new(Status::Fail, "drone", format!("the check failed: {e}"))))
            }
        }
    }
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, c)| c).collect()
}

/// One drone: connected, its firmware read, and disconnected.
async fn drone_check(
    what: String,
    uri: DroneUri,
    context: &LinkContext,
    cache: Option<FileTocCache>,
    timeouts: Timeouts,
) -> Check {
    let connected = match (&uri, cache) {
        (DroneUri::Udp(u), Some(c)) => DroneLink::connect_udp(u.addr, c, timeouts).await,
        (DroneUri::Udp(u), None) => DroneLink::connect_udp(u.addr, NoTocCache, timeouts).await,
        (DroneUri::Radio(r), Some(c)) => DroneLink::connect_uri(context, &r.to_string(), c, timeouts).await,
        (DroneUri::Radio(r), None) => {
            DroneLink::connect_uri(context, &r.to_string(), NoTocCache, timeouts).await
        }
    };
    match connected {
        Ok(link) => {
            let firmware = link.firmware().to_string();
            link.disconnect().await;
            Check::new(Status::Ok, what, format!("reachable, {firmware}"))
        }
        Err(e) => Check::new(Status::Fail, what, format!("not reachable: {e}")),
    }
}
