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

use rpf::runtime::{Options, Poses, StatusMode};
use rpf_planner::Vec2;
use rpf_station::{DroneUri, Fleet, RadioUri, RigidBody};

use crate::UsageError;
use crate::station_run;

/// `fleet` with its drones, radios and arena replaced by `n` drones on a ring, ten per radio.
fn ring(fleet: &Fleet, n: usize) -> anyhow::Result<Fleet> {
    let mut f = fleet.clone();
    let template = f
        .drones
        .first()
        .cloned()
        .ok_or_else(|| UsageError("the fleet file has no [[drone]] to copy for the bench".into()))?;
    let radio =
        f.radios.first().cloned().ok_or_else(|| UsageError("the fleet file has no [[radio]]".into()))?;
    let radius = (n as f64 * 0.6 / std::f64::consts::TAU).max(1.5);
    let half = radius + 1.5;
    f.arena.min = Vec2::new(-half, -half);
    f.arena.max = Vec2::new(half, half);
    f.arena.obstacles.clear();
    f.radios = (0..n.div_ceil(10))
        .map(|r| {
            let mut radio = radio.clone();
            radio.dongle = r as u8;
            radio.channel = 10 * r as u8;
            radio.pose_broadcast = false;
            radio.pose_rate_hz = radio.pose_rate_hz.min(f.mocap.rate_hz);
            radio
        })
        .collect();
    f.drones = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let start = Vec2::new(radius * a.cos(), radius * a.sin());
            let name = format!("cf{k}");
            let r = k / 10;
            let uri: RadioUri = format!("radio://{r}/{}/2M/E7E7E7E7{:02X}", 10 * r, k % 256)
                .parse()
                .map_err(|e| anyhow::anyhow!("bench URI: {e}"))?;
            Ok(rpf_station::Drone {
                name: name.clone(),
                rigid_body: RigidBody::Name(name),
                uri: DroneUri::Radio(uri),
                radio: Some(r),
                start,
                legs: vec![-start],
                enabled: true,
                ..template.clone()
            })
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(f)
}

/// Runs the bench for each fleet size; prints one line per size.
pub fn run(fleet: &Fleet, sizes: &[usize], seconds: f64) -> anyhow::Result<ExitCode> {
    if !(seconds.is_finite() && seconds >= 1.0) {
        return Err(UsageError(format!("--bench-seconds {seconds}: at least 1 second")).into());
    }
    let runtime = station_run::runtime()?;
    for &n in sizes {
        if n == 0 {
            return Err(UsageError("--bench-drones: a fleet needs at least one drone".into()).into());
        }
        let fleet = ring(fleet, n)?;
        let planning = station_run::planning(&fleet)?;
        let probe = Arc::new(Mutex::new(Vec::with_capacity(n * 1000)));
        let options = Options {
            fleet: fleet.clone(),
            fleet_text: String::new(),
            fleet_origin: "bench".into(),
            record: None,
            status: StatusMode::Quiet,
            bench: false,
            time_limit: Some(seconds),
            latency: Some(Arc::clone(&probe)),
            speed: 1.0,
            clock: rpf_mocap::Clock::system(),
            panic_tasks: Vec::new(),
        };
        runtime.block_on(async {
            let faults = rpf::dryrun::Faults::default();
            let (world, connectors, client) = {
                // The system clock: the latency probe compares receive times with it.
                let clock = rpf::dryrun::DryRunClock::system();
                rpf::dryrun::start(&fleet, &faults, 1.0, &clock).await?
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
        let mut samples = std::mem::take(&mut *probe.lock().unwrap_or_else(|p| p.into_inner()));
        if samples.is_empty() {
            return Err(anyhow::anyhow!("{n} drones: no external pose was sent"));
        }
        samples.sort();
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize].as_secs_f64() * 1e6;
        println!(
            "datagram → CRTP, {n} drones: p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs over {} poses ({} s, {} Hz mocap, {} planner)",
            at(0.5),
            at(0.99),
            at(1.0),
            samples.len(),
            seconds,
            fleet.mocap.rate_hz,
            fleet.planner.method
        );
        // Let the loopback drivers and sockets of this run wind down before the next.
        std::thread::sleep(Duration::from_millis(200));
    }
    Ok(ExitCode::SUCCESS)
}
