//! `rpf replay REC`: recorded poses drive the station. The frames play on the recording's
//! timeline, with the planner ticking at the recorded tick instants when the recording is
//! one of ours, so every tick plans from the very poses the flight planned from; the
//! setpoints go to simulated drones or, with `--radio real`, to real ones kept disarmed.
//! When the recording holds the flight's setpoints, the largest difference between the
//! recorded and the replayed ones is reported.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use rpf::recording::{FlightRecord, RecordedReport, compare_setpoints};
use rpf::runtime::Poses;
use rpf_fleet::Fleet;

use rpf::runtime::{errln, outln};

use crate::station_run::{self, RunArgs};
use crate::{UsageError, bounds};

/// Where the replayed setpoints go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RadioKind {
    /// Simulated Crazyflies behind loopback radios.
    Sim,
    /// The fleet's real drones over their Crazyradios, never armed (bench test).
    Real,
}

/// Arguments of `rpf replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording: an rpf MCAP file, a pcap/pcapng capture of NatNet, or a Motive CSV export.
    recording: PathBuf,
    /// The fleet file (default: the one stored in an rpf recording, else fleet.toml).
    #[arg(long, value_name = "FILE")]
    fleet: Option<PathBuf>,
    /// Playback speed (1 = as recorded), from 0.01 to 1000, or `max`: as fast as the machine
    /// goes. With simulated drones (`--radio sim`) the replay runs in simulated time, so every
    /// speed replays the same flight; real drones (`--radio real`) are on the wall clock, at
    /// most 20×.
    #[arg(long, value_name = "X|max", default_value = "1", value_parser = bounds::pace)]
    speed: rpf::runtime::DryRunSpeed,
    /// Where the setpoints go.
    #[arg(long, value_enum, default_value_t = RadioKind::Sim)]
    radio: RadioKind,
    /// Fail (exit 1) if a replayed setpoint differs from the recorded one by more than this, m
    /// (0 to 1000).
    #[arg(long, value_name = "M", value_parser = bounds::f64_in(0.0, 1000.0))]
    max_difference: Option<f64>,
    #[command(flatten)]
    run: RunArgs,
}

/// Runs `rpf replay`.
pub fn run(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    if args.radio == RadioKind::Real
        && !matches!(args.speed, rpf::runtime::DryRunSpeed::Times(x) if x <= 20.0)
    {
        return Err(UsageError(format!(
            "--speed {}: real drones replay on the wall clock, at most 20x (simulated ones, --radio sim, at any speed)",
            args.speed
        ))
        .into());
    }
    let path = &args.recording;
    let record = if rpf::recording::is_mcap(path) {
        Some(FlightRecord::read(path).map_err(|e| UsageError(e.to_string()))?)
    } else {
        None
    };
    // The fleet: --fleet, else the recording's own, else fleet.toml.
    let dir = tempfile::tempdir().context("a temporary directory for the recording's fleet file")?;
    let dir = dir.path();
    let fleet_path = match (&args.fleet, record.as_ref().and_then(|r| r.fleet_text.as_ref())) {
        (Some(p), _) => p.clone(),
        (None, Some(text)) => {
            let origin = record.as_ref().and_then(|r| r.fleet_origin.clone()).unwrap_or_default();
            // A policy file the stored fleet names is relative to where it was: see rebase_policy.
            let p = dir.join("fleet.toml");
            std::fs::write(&p, text).context("writing the recording's fleet file")?;
            errln!("fleet: the recording's copy of {origin}");
            let base = Path::new(&origin).parent().map(Path::to_path_buf).unwrap_or_default();
            return replay(args, &p, Some(base), record);
        }
        (None, None) => PathBuf::from("fleet.toml"),
    };
    replay(args, &fleet_path, None, record)
}

fn replay(
    args: &ReplayArgs,
    fleet_path: &Path,
    policy_base: Option<PathBuf>,
    record: Option<FlightRecord>,
) -> anyhow::Result<ExitCode> {
    let mut fleet = station_run::load_fleet(fleet_path)?;
    if let Some(base) = policy_base
        && let Some(note) =
            rpf_fleet::stored_fleet::rebase_policy(&mut fleet.planner.policy, fleet_path, &base)
    {
        errln!("note: {note}");
    }
    let (recording, reports) = read(args, &fleet, record.as_ref())?;
    let mut options = args.run.options("replay", fleet.clone(), fleet_path, args.radio == RadioKind::Real)?;
    // The recorded flight's time limit lands the replay at the same tick (--time-limit wins).
    if options.time_limit.is_none() {
        options.time_limit = record.as_ref().and_then(|r| r.time_limit_s);
    }
    let planning = station_run::planning(&fleet)?;
    let poses = poses(args, &fleet, record.as_ref(), recording, reports)?;
    let outcome = fly(args.radio, args.speed, &fleet, options, planning, poses)?;
    let code = args.run.report(&outcome)?;
    Ok(compare(args, &fleet, record, &outcome).unwrap_or(code))
}

/// The recording's frames, and the drones' link reports a flight recording of rpf holds.
fn read(
    args: &ReplayArgs,
    fleet: &Fleet,
    record: Option<&FlightRecord>,
) -> anyhow::Result<(rpf_mocap::Recording, Vec<RecordedReport>)> {
    let path = &args.recording;
    // A recording with the drones' link reports holds every input the flight took, the
    // on-board poses of a fleet that positions itself among them.
    let reports = record.map_or_else(Vec::new, |r| r.reports.clone());
    if fleet.mocap.onboard() && reports.is_empty() {
        return Err(UsageError(format!(
            "{}: the fleet positions itself ([mocap] source = \"onboard\"), and rpf replay plays Motive's \
             recorded datagrams, which such a flight has none of; its pose samples are on /mocap/poses \
             for Foxglove (docs/fleet.md, \"Positions on board\")",
            path.display()
        ))
        .into());
    }
    let recording = rpf::recording::read_poses(path, rpf::runtime::up_axis(fleet))
        .map_err(|e| UsageError(e.to_string()))?;
    if let Some(why) = recording.truncated() {
        errln!("warning: {} is cut short ({why}); replaying what it holds", path.display());
    }
    if recording.is_empty() && reports.is_empty() {
        return Err(UsageError(format!("{}: no mocap frames to replay", path.display())).into());
    }
    Ok((recording, reports))
}

/// What the replay plays: the recording's frames on its timeline, at its tick instants when
/// it has them, with the flight's commands and link reports.
fn poses(
    args: &ReplayArgs,
    fleet: &Fleet,
    record: Option<&FlightRecord>,
    recording: rpf_mocap::Recording,
    reports: Vec<RecordedReport>,
) -> anyhow::Result<Poses> {
    let path = &args.recording;
    let (origin, ticks, recorded_speed) = match record {
        Some(r) => (r.clock_origin, r.ticks.clone(), r.clock_speed.unwrap_or(1.0)),
        None => (None, Vec::new(), 1.0),
    };
    let frames: std::collections::VecDeque<_> = recording.collect();
    let kept =
        rpf::runtime::replay_ticks(&frames, origin, ticks, recorded_speed, fleet.safety.land_timeout_s)
            .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    if kept.dropped > 0 {
        errln!(
            "warning: {}: {} recorded ticks after t = {:.1} s, long after the last mocap frame at {:.1} s, are not replayed",
            path.display(),
            kept.dropped,
            kept.limit_s,
            kept.last_frame_s
        );
    }
    let ticks = kept.ticks;
    // A steered flight's commands, given to the replay at the times the flight took them.
    let commands = record.map_or_else(Vec::new, |r| r.commands.iter().map(|c| (c.t, c.command)).collect());
    // Simulated drones replay in simulated time, at the pace asked for; real ones at the
    // speed asked for on the wall clock.
    let speed = match (args.radio, args.speed) {
        (RadioKind::Real, rpf::runtime::DryRunSpeed::Times(x)) => x,
        _ => 1.0,
    };
    if record.is_some() && reports.is_empty() {
        errln!(
            "note: {} holds no link reports (made before rpf recorded them): the replay takes its own \
             drones' reports and skips the pre-flight gates",
            path.display()
        );
    }
    Ok(Poses::Replay { frames, origin, ticks, speed, recorded_speed, commands, reports })
}

/// The replay against the recording: its events when the recording holds every input, its
/// setpoints when it holds the flight's. Exit 1 (`Some`) when they differ and
/// `--max-difference` asks for the same flight; `None` leaves the run's own exit code.
fn compare(
    args: &ReplayArgs,
    fleet: &Fleet,
    record: Option<FlightRecord>,
    outcome: &rpf::runtime::Outcome,
) -> Option<ExitCode> {
    let mut failed = false;
    if let Some(record) = record.as_ref().filter(|r| !r.reports.is_empty()) {
        // A recording of every input: the replay must decide what the flight decided.
        let events = rpf::recording::compare_events(&record.events, &outcome.events, 1e-6);
        outln!("events: {events}");
        if args.max_difference.is_some() && !events.same() {
            errln!("error: the replay's events differ from the recording's");
            failed = true;
        }
    }
    if let Some(record) = record.filter(|r| !r.setpoints.is_empty()) {
        let replayed = outcome.replayed_setpoints(fleet);
        let tolerance = 0.5 / fleet.planner.rate_hz;
        let comparison = compare_setpoints(&record.setpoints, &replayed, tolerance);
        outln!("setpoints: {comparison}");
        if let Some(max) = args.max_difference
            && (comparison.max_position_diff_m > max || comparison.compared == 0)
        {
            errln!("error: replayed setpoints differ by more than --max-difference {max} m");
            failed = true;
        }
    }
    failed.then_some(ExitCode::FAILURE)
}

/// Flies the replay: its setpoints go to simulated drones, or to the fleet's real ones
/// kept disarmed.
fn fly(
    radio: RadioKind,
    pace: rpf::runtime::DryRunSpeed,
    fleet: &Fleet,
    mut options: rpf::runtime::Options,
    planning: rpf_station::Planning,
    poses: Poses,
) -> anyhow::Result<rpf::runtime::Outcome> {
    let runtime = match radio {
        RadioKind::Sim => station_run::simulated_runtime()?,
        RadioKind::Real => station_run::runtime()?,
    };
    runtime.block_on(async {
        let signals = rpf::runtime::stop_signals();
        match radio {
            RadioKind::Sim => {
                // Simulated drones take the setpoints; Motive is the recording, so the
                // world's own simulated Motive is not used. Everything runs on simulated
                // time, the replay's timeline included.
                let faults = rpf::dryrun::Faults::default();
                let clock = rpf::dryrun::DryRunClock::simulated();
                options.clock = clock.mocap();
                options.simulated = Some(pace);
                let (world, connectors, _client) = rpf::dryrun::start(fleet, &faults, &clock).await?;
                let outcome = rpf::runtime::run(options, planning, poses, connectors, vec![], signals).await;
                drop(world);
                Ok::<_, anyhow::Error>(outcome?)
            }
            RadioKind::Real => {
                let cache =
                    rpf_link::radio::FileTocCache::new(".rpf/toc").context("the TOC cache .rpf/toc")?;
                let context = std::sync::Arc::new(crazyflie_lib::crazyflie_link::LinkContext::new());
                let connectors = crate::fly::radio_connectors(fleet, &cache, &context);
                Ok(rpf::runtime::run(options, planning, poses, connectors, vec![], signals).await?)
            }
        }
    })
}
