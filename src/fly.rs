//! `rpf fly`: the fleet file's drones over their Crazyradios (or over UDP, for drones that
//! CrazySim or `rpf sim --serve` serve), under the configured Motive or, with `[mocap]
//! source = "onboard"`, on the drones' own position estimates.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context as _;
use crazyflie_lib::crazyflie_link::LinkContext;
use rpf::runtime::Poses;
use rpf::runtime::drone::Connector;
use rpf_fleet::{DroneUri, Fleet};
use rpf_link::client::{DroneLink, Timeouts};
use rpf_link::radio::{FileTocCache, PoseBroadcaster};
use rpf_mocap::LiveClient;

use crate::station_run::{self, RunArgs};

/// Arguments of `rpf fly`.
#[derive(Debug, clap::Args)]
pub struct FlyArgs {
    /// The fleet file.
    #[arg(default_value = "fleet.toml")]
    file: PathBuf,
    /// Where crazyflie-lib's TOCs are cached, so reconnecting skips the download.
    #[arg(long, value_name = "DIR", default_value = ".rpf/toc")]
    toc_cache: PathBuf,
    #[command(flatten)]
    run: RunArgs,
}

/// Runs `rpf fly`.
pub fn run(args: &FlyArgs) -> anyhow::Result<ExitCode> {
    let fleet = station_run::load_fleet(&args.file)?;
    let options = args.run.options("fly", fleet.clone(), &args.file, false)?;
    let planning = station_run::planning(&fleet)?;
    let cache = FileTocCache::new(&args.toc_cache)
        .with_context(|| format!("the TOC cache {}", args.toc_cache.display()))?;
    let runtime = station_run::runtime()?;
    let outcome = runtime.block_on(async {
        let context = Arc::new(LinkContext::new());
        let poses: Poses = if fleet.mocap.onboard() {
            Poses::Onboard
        } else {
            Poses::Live(Box::new(connect_motive(&fleet).await?))
        };
        let connectors = radio_connectors(&fleet, &cache, &context);
        let broadcasters = broadcasters(&fleet, &context).await?;
        let signals = rpf::runtime::stop_signals();
        Ok::<_, anyhow::Error>(
            rpf::runtime::run(options, planning, poses, connectors, broadcasters, signals).await?,
        )
    })?;
    args.run.report(&outcome)
}

/// The NatNet client `[mocap]` describes, its handshake started (the station loop records
/// it and warns when Motive does not answer).
pub async fn connect_motive(fleet: &Fleet) -> anyhow::Result<LiveClient> {
    let config = rpf::runtime::natnet_client_config(fleet);
    let server = config.session.server;
    LiveClient::open(config).await.with_context(|| {
        format!("opening the NatNet client for Motive at {server} (is local_interface this PC's address?)")
    })
}

/// A packed-pose broadcaster for each radio with `pose_broadcast = true` that an enabled
/// drone flies through: a radio that only spares name (or a fleet flown over UDP, or one
/// positioned on board, which forwards no pose) is never opened, so it need not be plugged
/// in.
pub async fn broadcasters(
    fleet: &Fleet,
    context: &LinkContext,
) -> anyhow::Result<Vec<Option<PoseBroadcaster>>> {
    let mut out = Vec::with_capacity(fleet.radios.len());
    for (i, r) in fleet.radios.iter().enumerate() {
        if r.pose_broadcast && !fleet.mocap.onboard() && fleet.on_radio(i).next().is_some() {
            let b =
                PoseBroadcaster::new(context, usize::from(r.dongle), r.channel).await.with_context(|| {
                    format!("[[radio]] dongle {} channel {}: pose broadcasts", r.dongle, r.channel)
                })?;
            out.push(Some(b));
        } else {
            out.push(None);
        }
    }
    Ok(out)
}

/// One connector per enabled drone: through its Crazyradio, or over UDP.
pub fn radio_connectors(
    fleet: &Fleet,
    cache: &FileTocCache,
    context: &Arc<LinkContext>,
) -> Vec<Option<Connector>> {
    let connect = rpf_station::duration::bounded(
        fleet.safety.connect_timeout_s,
        0.0,
        rpf_station::duration::MAX_SECONDS,
    );
    let timeouts = Timeouts { connect, ..Timeouts::default() };
    fleet
        .drones
        .iter()
        .map(|d| {
            if !d.enabled {
                return None;
            }
            let cache = cache.clone();
            // Called again if the link dies while the drone can still be caught.
            let connect: Connector = match &d.uri {
                DroneUri::Udp(u) => {
                    let addr = u.addr;
                    Box::new(move || {
                        let cache = cache.clone();
                        Box::pin(async move { DroneLink::connect_udp(addr, cache, timeouts).await })
                    })
                }
                DroneUri::Radio(u) => {
                    // The silence the station waits for: link_lost_s, or three telemetry
                    // periods if longer (as the drone task counts it).
                    let silence_s = fleet.safety.link_lost_s.max(3.0 / d.log_rate_hz);
                    let uri = rpf_link::link_timeout::with_link_timeout(&u.to_string(), silence_s);
                    let context = Arc::clone(context);
                    Box::new(move || {
                        let (cache, context, uri) = (cache.clone(), Arc::clone(&context), uri.clone());
                        Box::pin(async move { DroneLink::connect_uri(&context, &uri, cache, timeouts).await })
                    })
                }
            };
            Some(connect)
        })
        .collect()
}
