//! `rpf sim --bench`: the station's latency from a NatNet datagram's arrival to the CRTP
//! packets it causes, measured through the whole dry-run stack. Fleets of 10 and 50
//! simulated drones (ten per loopback radio, in a ring) fly with the fleet file's planner
//! while the simulated Motive streams at its rate; for every external pose sent, the drone
//! task notes the time from the datagram's receive stamp (taken by the NatNet client as it
//! reads the socket) to crazyflie-lib accepting the pose packet. In between: decoding, the
//! flight's pose store and pacing, the watch channel to the drone task, and the planner
//! ticks that share the station task.

use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rpf::runtime::{Options, Poses};
use rpf_fleet::Fleet;
use rpf_station::bench_fleet::{self, BenchFleetError};
use rpf_station::percentiles::Percentiles;

use crate::UsageError;
use crate::station_run;

/// Runs the bench for each fleet size; prints one line per size.
pub fn run(fleet: &Fleet, sizes: &[usize], seconds: f64) -> anyhow::Result<ExitCode> {
    if !(seconds.is_finite() && seconds >= 1.0) {
        return Err(UsageError(format!("--bench-seconds {seconds}: at least 1 second")).into());
    }
    let runtime = station_run::runtime()?;
    for &n in sizes {
        let fleet = bench_fleet::ring(fleet, n).map_err(|e| match e {
            BenchFleetError::NoDrone | BenchFleetError::NoRadio => {
                anyhow::Error::new(UsageError(e.to_string()))
            }
            other => anyhow::Error::new(other),
        })?;
        let planning = station_run::planning(&fleet)?;
        let probe = Arc::new(Mutex::new(Vec::with_capacity(n * 1000)));
        // A benchmark of the station's latency: nothing beside it (no recording, no live view).
        let options = Options {
            fleet_origin: "bench".into(),
            time_limit: Some(seconds),
            latency: Some(Arc::clone(&probe)),
            ..Options::new(fleet.clone())
        };
        runtime.block_on(async {
            let faults = rpf::dryrun::Faults::default();
            let (world, connectors, client) = {
                // The system clock: the latency probe compares receive times with it.
                let clock = rpf::dryrun::DryRunClock::system();
                rpf::dryrun::start(&fleet, &faults, &clock).await?
            };
            let (_keep, signals) = tokio::sync::mpsc::unbounded_channel();
            let outcome = rpf::runtime::run(
                options,
                planning,
                Poses::Live(Box::new(client)),
                connectors,
                vec![],
                signals,
            )
            .await;
            drop(world);
            drop(_keep);
            Ok::<_, anyhow::Error>(outcome.map(|_| ())?)
        })?;
        let samples = std::mem::take(&mut *probe.lock().unwrap_or_else(|p| p.into_inner()));
        let Some(p) = Percentiles::of(samples) else {
            return Err(anyhow::anyhow!("{n} drones: no external pose was sent"));
        };
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        println!(
            "datagram → CRTP, {n} drones: p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs over {} poses ({} s, {} Hz mocap, {} planner)",
            us(p.p50),
            us(p.p99),
            us(p.max),
            p.count,
            seconds,
            fleet.mocap.rate_hz,
            fleet.planner.method
        );
        // Let the loopback drivers and sockets of this run wind down before the next.
        std::thread::sleep(Duration::from_millis(200));
    }
    Ok(ExitCode::SUCCESS)
}
