//! `rpf doctor [FLEET]`: what a lab checks before its first flight, one line per check: the
//! fleet file, the Crazyradios (present, and permitted to this user), each drone (reachable,
//! and its firmware), Motive (answering, streaming at the fleet's rate, every drone's rigid
//! body present, named as the fleet says and standing at its start). A check that cannot run
//! because an earlier one failed says so (`skip`) rather than failing again. Nothing here
//! panics: the USB layer's panics are contained by rpf-link (`client::usb`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use rpf::runtime::outln;
use rpf_link::client::usb::{self, RadioPresent, UsbUnavailable};
use rpf_link::client::{DroneLink, Timeouts};
use rpf_link::radio::FileTocCache;
use rpf_mocap::{ClientConfig, LiveClient, PoseFrame};
use rpf_station::{Drone, DroneUri, Fleet, RigidBody, Transmission};

/// Arguments of `rpf doctor`.
#[derive(Debug, clap::Args)]
pub struct DoctorArgs {
    /// The fleet file.
    #[arg(default_value = "fleet.toml")]
    file: PathBuf,
    /// Seconds to wait for Motive's answer and for each drone's handshake (at most a minute).
    #[arg(long, default_value_t = 5.0, value_parser = crate::bounds::f64_above(0.0, 60.0))]
    timeout: f64,
    /// Seconds of Motive's stream to measure its rate over (at most a minute).
    #[arg(long, default_value_t = 1.0, value_parser = crate::bounds::f64_above(0.0, 60.0))]
    listen: f64,
    /// Where crazyflie-lib's TOCs are cached (as `rpf fly`), so the flight after skips them.
    #[arg(long, value_name = "DIR", default_value = ".rpf/toc")]
    toc_cache: PathBuf,
}

/// How a check came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// As the fleet file says.
    Ok,
    /// Worth knowing; the fleet can fly.
    Warn,
    /// Not as the fleet file says: fix it before flying.
    Fail,
    /// Not run, because what it needs failed (said on its own line).
    Skip,
}

/// One check's line.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// How it came out.
    pub status: Status,
    /// What was checked ("radio 0", "cf1", "Motive").
    pub what: String,
    /// What was found and, for a failure, what to do.
    pub detail: String,
}

impl Check {
    fn new(status: Status, what: impl Into<String>, detail: impl Into<String>) -> Self {
        Check { status, what: what.into(), detail: detail.into() }
    }
}

impl std::fmt::Display for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let word = match self.status {
            Status::Ok => "ok  ",
            Status::Warn => "warn",
            Status::Fail => "FAIL",
            Status::Skip => "skip",
        };
        // One line, whatever a library's message holds.
        let detail = self.detail.replace(['\n', '\r'], " ");
        write!(f, "{word} {}: {detail}", self.what)
    }
}

/// Runs every check and prints each as it comes; exits 1 when any failed.
pub fn run(args: &DoctorArgs) -> anyhow::Result<ExitCode> {
    let mut failed = false;
    let mut say = |c: Check| {
        failed |= c.status == Status::Fail;
        outln!("{c}");
    };
    let fleet = match rpf_station::check_file(&args.file) {
        Err(e) => {
            say(Check::new(Status::Fail, "fleet", e.to_string()));
            return Ok(ExitCode::FAILURE);
        }
        Ok(checked) => match checked.fleet {
            Some(fleet) => {
                say(Check::new(Status::Ok, "fleet", format!("{} checks", args.file.display())));
                fleet
            }
            None => {
                let n = checked.diagnostics.error_count();
                let detail = format!(
                    "{}: {n} error{}; `rpf check {0}` shows them",
                    args.file.display(),
                    if n == 1 { "" } else { "s" }
                );
                say(Check::new(Status::Fail, "fleet", detail));
                return Ok(ExitCode::FAILURE);
            }
        },
    };
    let timeout = Duration::from_secs_f64(args.timeout);
    let listen = Duration::from_secs_f64(args.listen);
    let cache = FileTocCache::new(&args.toc_cache).ok();
    let needs_usb = fleet.enabled().any(|d| matches!(d.uri, DroneUri::Radio(_)));
    let present = needs_usb.then(usb::radios);
    for c in radio_checks(&fleet, present.as_ref()) {
        say(c);
    }
    let runtime = crate::station_run::runtime()?;
    runtime.block_on(async {
        for c in drone_checks(&fleet, present.as_ref(), cache, timeout).await {
            say(c);
        }
        for c in motive_checks(&fleet, timeout, listen).await {
            say(c);
        }
    });
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// The fleet's radios against what is on the bus (`None`: no drone flies through a radio).
pub fn radio_checks(
    fleet: &Fleet,
    present: Option<&Result<Vec<RadioPresent>, UsbUnavailable>>,
) -> Vec<Check> {
    let Some(present) = present else {
        return vec![Check::new(
            Status::Ok,
            "radios",
            "none needed: every enabled drone is reached over UDP",
        )];
    };
    let present = match present {
        Err(e) => return vec![Check::new(Status::Fail, "radios", format!("{e}; {}", usb::USB_HINT))],
        Ok(p) => p,
    };
    let mut out = Vec::new();
    for (i, r) in fleet.radios.iter().enumerate() {
        let what = format!("radio {} (channel {})", r.dongle, r.channel);
        if fleet.on_radio(i).next().is_none() {
            out.push(Check::new(Status::Skip, what, "no enabled drone flies through it"));
            continue;
        }
        let found = present.iter().find(|p| p.index == usize::from(r.dongle));
        out.push(match found {
            None => Check::new(
                Status::Fail,
                what,
                format!(
                    "no Crazyradio at index {} ({} of USB 1915:7777 plugged in); plug it in",
                    r.dongle,
                    present.len()
                ),
            ),
            Some(p) if p.denied() => Check::new(
                Status::Fail,
                what,
                format!(
                    "plugged in (bus {} address {}) but this user may not open it: {}",
                    p.bus,
                    p.address,
                    usb::UDEV_HINT
                ),
            ),
            Some(RadioPresent { access: Err(e), bus, address, .. }) => {
                Check::new(Status::Fail, what, format!("bus {bus} address {address} does not open: {e}"))
            }
            Some(p) => Check::new(
                Status::Ok,
                what,
                format!("present and permitted (bus {} address {})", p.bus, p.address),
            ),
        });
    }
    out
}

/// Each enabled drone connected (concurrently) and its firmware read; radio drones whose
/// radio failed above are skipped.
async fn drone_checks(
    fleet: &Fleet,
    present: Option<&Result<Vec<RadioPresent>, UsbUnavailable>>,
    cache: Option<FileTocCache>,
    timeout: Duration,
) -> Vec<Check> {
    let context = std::sync::Arc::new(crazyflie_lib::crazyflie_link::LinkContext::new());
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
        tasks.spawn(async move {
            let connected = match (&uri, cache) {
                (DroneUri::Udp(u), Some(c)) => DroneLink::connect_udp(u.addr, c, timeouts).await,
                (DroneUri::Udp(u), None) => {
                    DroneLink::connect_udp(u.addr, crazyflie_lib::NoTocCache, timeouts).await
                }
                (DroneUri::Radio(r), Some(c)) => {
                    DroneLink::connect_uri(&context, &r.to_string(), c, timeouts).await
                }
                (DroneUri::Radio(r), None) => {
                    DroneLink::connect_uri(&context, &r.to_string(), crazyflie_lib::NoTocCache, timeouts)
                        .await
                }
            };
            let check = match connected {
                Ok(link) => {
                    let firmware = link.firmware().to_string();
                    link.disconnect().await;
                    Check::new(Status::Ok, what, format!("reachable, {firmware}"))
                }
                Err(e) => Check::new(Status::Fail, what, format!("not reachable: {e}")),
            };
            (i, check)
        });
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

/// Motive: answering, streaming at `rate_hz`, and every drone's rigid body as the fleet says.
async fn motive_checks(fleet: &Fleet, timeout: Duration, listen: Duration) -> Vec<Check> {
    let m = &fleet.mocap;
    if m.onboard() {
        return vec![Check::new(
            Status::Ok,
            "Motive",
            "none needed: the drones position themselves (source = \"onboard\")",
        )];
    }
    let server = std::net::SocketAddr::new(m.server, m.command_port);
    let mut config = ClientConfig::new(server, rpf::runtime::mode(fleet));
    config.local = m.local_interface;
    config.data_port = m.data_port;
    config.multicast_group = m.multicast_group;
    config.session.up_axis = rpf::runtime::up_axis(fleet);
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
    out.push(rate_check(&frames, m.rate_hz));
    out.extend(body_checks(fleet, frames.last()));
    out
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

/// Every enabled drone's rigid body in `frame`: there, named as the fleet says, tracked, and
/// within `start_tolerance` of its start.
pub fn body_checks(fleet: &Fleet, frame: Option<&PoseFrame>) -> Vec<Check> {
    let Some(frame) = frame else {
        return vec![Check::new(Status::Skip, "rigid bodies", "no frame to look in")];
    };
    let streamed: Vec<String> = frame
        .bodies
        .iter()
        .map(|b| b.name.as_deref().map_or_else(|| format!("id {}", b.id), str::to_owned))
        .collect();
    fleet.enabled().map(|d| body_check(d, frame, &streamed)).collect()
}

fn body_check(d: &Drone, frame: &PoseFrame, streamed: &[String]) -> Check {
    let what = format!("{} rigid body {}", d.name, d.rigid_body);
    let body = frame.bodies.iter().find(|b| match &d.rigid_body {
        RigidBody::Name(n) => b.name.as_deref() == Some(n.as_str()),
        RigidBody::Id(id) => b.id == *id,
    });
    let Some(body) = body else {
        let near = match &d.rigid_body {
            RigidBody::Name(n) => streamed.iter().find(|s| s.eq_ignore_ascii_case(n) || s.trim() == n.trim()),
            RigidBody::Id(_) => None,
        };
        let hint = near.map_or_else(
            || "name the asset in Motive's Assets pane as the fleet does, or set its rigid_body".to_owned(),
            |s| format!("Motive streams \"{s}\": names must match exactly"),
        );
        return Check::new(
            Status::Fail,
            what,
            format!("not streamed (Motive streams {}); {hint}", list(streamed)),
        );
    };
    if !body.valid {
        return Check::new(
            Status::Fail,
            what,
            "streamed but not tracked: are its markers visible to the cameras?",
        );
    }
    let [x, y, z] = body.position.map(f64::from);
    let off_m = ((x - d.start.x).powi(2) + (y - d.start.y).powi(2)).sqrt();
    let at = format!("at ({x:.2}, {y:.2}, {z:.2})");
    if off_m > d.start_tolerance {
        Check::new(
            Status::Fail,
            what,
            format!(
                "{at}, {off_m:.2} m from its start ({:.2}, {:.2}), more than start_tolerance = {}: place it there or fix its start",
                d.start.x, d.start.y, d.start_tolerance
            ),
        )
    } else {
        Check::new(Status::Ok, what, format!("{at}, {off_m:.2} m from its start"))
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "no rigid body".to_owned() } else { names.join(", ") }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn fleet() -> Fleet {
        rpf_station::Fleet::from_toml(crate::init::DEFAULT_FLEET, "fleet.toml").unwrap()
    }

    fn frame(n: i32, t: f64, bodies: Vec<rpf_mocap::BodyPose>) -> PoseFrame {
        PoseFrame {
            frame_number: n,
            timestamp: t,
            mid_exposure: None,
            server_latency: None,
            received: Duration::ZERO,
            models_changed: false,
            bodies,
        }
    }

    fn body(id: i32, name: &str, x: f32, y: f32) -> rpf_mocap::BodyPose {
        rpf_mocap::BodyPose {
            id,
            name: Some(Arc::from(name)),
            position: [x, y, 0.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            valid: true,
            mean_marker_error: 0.0,
        }
    }

    #[test]
    fn the_rate_is_the_cameras_and_a_wrong_one_fails_naming_the_key() {
        let at = |hz: f64, keep: i32| {
            (0..120)
                .filter(|n| n % keep == 0)
                .map(|n| frame(n, f64::from(n) / hz, vec![]))
                .collect::<Vec<_>>()
        };
        assert_eq!(rate_check(&at(120.0, 1), 120.0).status, Status::Ok);
        let slow = rate_check(&at(100.0, 1), 120.0);
        assert_eq!(slow.status, Status::Fail);
        assert!(slow.detail.starts_with("100 Hz") && slow.detail.contains("rate_hz = 120"), "{slow}");
        let lossy = rate_check(&at(120.0, 2), 120.0);
        assert_eq!(lossy.status, Status::Warn, "{lossy}");
        assert!(lossy.detail.contains("50 % of frames"), "{lossy}");
        assert_eq!(rate_check(&[], 120.0).status, Status::Fail);
    }

    #[test]
    fn bodies_are_found_by_name_placed_at_their_start_and_near_names_are_named() {
        let f = fleet();
        let mut bodies: Vec<_> = f
            .enabled()
            .enumerate()
            .map(|(i, d)| body(i as i32 + 1, &d.name, d.start.x as f32, d.start.y as f32))
            .collect();
        assert!(body_checks(&f, Some(&frame(1, 0.0, bodies.clone()))).iter().all(|c| c.status == Status::Ok));
        bodies[0].name = Some(Arc::from("CF1"));
        bodies[1].position[0] += 1.0;
        bodies[2].valid = false;
        let checks = body_checks(&f, Some(&frame(1, 0.0, bodies)));
        assert_eq!(checks[0].status, Status::Fail);
        assert!(
            checks[0].detail.contains("Motive streams \"CF1\": names must match exactly"),
            "{}",
            checks[0]
        );
        assert!(checks[1].detail.contains("more than start_tolerance"), "{}", checks[1]);
        assert!(checks[2].detail.contains("not tracked"), "{}", checks[2]);
        assert!(checks[3..].iter().all(|c| c.status == Status::Ok));
    }

    #[test]
    fn radios_missing_denied_or_without_usb_fail_with_the_fix() {
        let f = fleet();
        let none = radio_checks(&f, Some(&Err(UsbUnavailable { reason: "Input/Output Error".into() })));
        assert_eq!(none.len(), 1);
        assert!(
            none[0].to_string().starts_with("FAIL radios: USB unavailable")
                && none[0].detail.contains("udev")
        );
        let denied =
            RadioPresent { index: 0, bus: 1, address: 4, access: Err("Access: Access denied".into()) };
        let checks = radio_checks(&f, Some(&Ok(vec![denied])));
        assert_eq!(checks.len(), 2);
        assert!(
            checks[0].detail.contains("may not open it") && checks[0].detail.contains("99-bitcraze.rules")
        );
        assert!(checks[1].detail.starts_with("no Crazyradio at index 1 (1 of USB"), "{}", checks[1]);
        let ok = |index| RadioPresent { index, bus: 1, address: 4, access: Ok(()) };
        assert!(radio_checks(&f, Some(&Ok(vec![ok(0), ok(1)]))).iter().all(|c| c.status == Status::Ok));
        assert_eq!(radio_checks(&f, None)[0].status, Status::Ok);
    }

    #[test]
    fn a_check_is_one_line() {
        let c = Check::new(Status::Fail, "cf1", "a\nb");
        assert_eq!(c.to_string(), "FAIL cf1: a b");
    }
}
