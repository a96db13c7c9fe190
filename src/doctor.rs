//! `rpf doctor [FLEET]`: what a lab checks before its first flight, one line per check, as
//! each comes (the checks are rpf-runtime's `doctor`): the fleet file, the Crazyradios, each
//! drone, Motive and the rigid bodies. Exits 1 when any check failed.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use rpf::runtime::doctor::{self, Check, Status};
use rpf::runtime::outln;
use rpf_fleet::DroneUri;
use rpf_link::client::usb;
use rpf_link::radio::FileTocCache;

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

/// Runs every check and prints each as it comes; exits 1 when any failed.
pub fn run(args: &DoctorArgs) -> anyhow::Result<ExitCode> {
    let mut failed = false;
    let mut say = |c: Check| {
        failed |= c.status == Status::Fail;
        outln!("{c}");
    };
    let (check, fleet) = doctor::fleet_check(&args.file);
    say(check);
    let Some(fleet) = fleet else { return Ok(ExitCode::FAILURE) };
    let timeout = Duration::from_secs_f64(args.timeout);
    let listen = Duration::from_secs_f64(args.listen);
    let cache = FileTocCache::new(&args.toc_cache).ok();
    let needs_usb = fleet.enabled().any(|d| matches!(d.uri, DroneUri::Radio(_)));
    let present = needs_usb.then(usb::radios);
    for c in doctor::radio_checks(&fleet, present.as_ref()) {
        say(c);
    }
    let runtime = crate::station_run::runtime()?;
    runtime.block_on(async {
        for c in doctor::drone_checks(&fleet, present.as_ref(), cache, timeout).await {
            say(c);
        }
        for c in doctor::motive_checks(&fleet, timeout, listen).await {
            say(c);
        }
    });
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}
