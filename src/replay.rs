//! `rpf replay REC`: recorded poses drive the station. The frames play on the recording's
//! timeline, with the planner ticking at the recorded tick instants when the recording is
//! one of ours, so every tick plans from the very poses the flight planned from; the
//! setpoints go to simulated drones or, with `--radio real`, to real ones kept disarmed.
//! When the recording holds the flight's setpoints, the largest difference between the
//! recorded and the replayed ones is reported.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use rpf::recording::{FlightRecord, RecordedSetpoint, compare_setpoints};
use rpf::runtime::Poses;
use rpf_mocap::Recording;
use rpf_planner::{PolicySource, Shipped};
use rpf_station::{Action, Fleet};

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
    /// Playback speed (1 = as recorded), from 0.01 to 20.
    #[arg(long, default_value_t = 1.0, value_parser = bounds::f64_in(0.01, 20.0))]
    speed: f64,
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
    if !(args.speed.is_finite() && args.speed > 0.0) {
        return Err(UsageError(format!("--speed {}: must be a positive number", args.speed)).into());
    }
    let path = &args.recording;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let record = if ext == "mcap" {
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
            eprintln!("fleet: the recording's copy of {origin}");
            let base = Path::new(&origin).parent().map(Path::to_path_buf).unwrap_or_default();
            return replay(args, &p, Some(base), record, &ext);
        }
        (None, None) => PathBuf::from("fleet.toml"),
    };
    replay(args, &fleet_path, None, record, &ext)
}

fn replay(
    args: &ReplayArgs,
    fleet_path: &Path,
    policy_base: Option<PathBuf>,
    record: Option<FlightRecord>,
    ext: &str,
) -> anyhow::Result<ExitCode> {
    let mut fleet = station_run::load_fleet(fleet_path)?;
    if let Some(base) = policy_base
        && let Some(note) = rebase_policy(&mut fleet.planner.policy, fleet_path, &base)
    {
        eprintln!("note: {note}");
    }
    let path = &args.recording;
    if fleet.mocap.onboard() {
        return Err(UsageError(format!(
            "{}: the fleet positions itself ([mocap] source = \"onboard\"), and rpf replay plays Motive's \
             recorded datagrams, which such a flight has none of; its pose samples are on /mocap/poses \
             for Foxglove (docs/fleet.md, \"Positions on board\")",
            path.display()
        ))
        .into());
    }
    let up = rpf::runtime::up_axis(&fleet);
    let recording = match ext {
        "mcap" => Recording::from_mcap(path, up),
        "pcap" | "pcapng" => Recording::from_capture(path, up),
        "csv" => Recording::from_motive_csv(path, up),
        _ => {
            return Err(UsageError(format!(
                "{}: not a recording rpf reads (.mcap, .pcap, .pcapng or .csv)",
                path.display()
            ))
            .into());
        }
    }
    .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    if let Some(why) = recording.truncated() {
        eprintln!("warning: {} is cut short ({why}); replaying what it holds", path.display());
    }
    if recording.is_empty() {
        return Err(UsageError(format!("{}: no mocap frames to replay", path.display())).into());
    }
    let options = args.run.options("replay", fleet.clone(), fleet_path, args.radio == RadioKind::Real)?;
    let planning = station_run::planning(&fleet)?;
    let (origin, ticks, recorded_speed) = match &record {
        Some(r) => (r.clock_origin, r.ticks.clone(), r.clock_speed.unwrap_or(1.0)),
        None => (None, Vec::new(), 1.0),
    };
    let frames: std::collections::VecDeque<_> = recording.collect();
    let ticks = timeline(path, &frames, origin, ticks, recorded_speed, fleet.safety.land_timeout_s)?;
    let poses = Poses::Replay { frames, origin, ticks, speed: args.speed, recorded_speed };
    let runtime = station_run::runtime()?;
    let outcome = runtime.block_on(async {
        let signals = station_run::signals();
        match args.radio {
            RadioKind::Sim => {
                // Simulated drones take the setpoints; Motive is the recording, so the
                // world's own simulated Motive is not used.
                let faults = rpf::dryrun::Faults::default();
                let clock = rpf::dryrun::DryRunClock::system();
                let (world, connectors, _client) = rpf::dryrun::start(&fleet, &faults, 1.0, &clock).await?;
                let outcome = rpf::runtime::run(options, planning, poses, connectors, vec![], signals).await;
                drop(world);
                Ok::<_, anyhow::Error>(outcome?)
            }
            RadioKind::Real => {
                let cache =
                    rpf_link::radio::FileTocCache::new(".rpf/toc").context("the TOC cache .rpf/toc")?;
                let context = std::sync::Arc::new(crazyflie_lib::crazyflie_link::LinkContext::new());
                let connectors = crate::fly::radio_connectors(&fleet, &cache, &context);
                Ok(rpf::runtime::run(options, planning, poses, connectors, vec![], signals).await?)
            }
        }
    })?;
    let mut code = args.run.report(&outcome)?;
    if let Some(record) = record.filter(|r| !r.setpoints.is_empty()) {
        let replayed = replayed_setpoints(&fleet, &outcome.setpoints);
        let tolerance = 0.5 / fleet.planner.rate_hz;
        let comparison = compare_setpoints(&record.setpoints, &replayed, tolerance);
        println!("setpoints: {comparison}");
        if let Some(max) = args.max_difference
            && (comparison.max_position_diff_m > max || comparison.compared == 0)
        {
            eprintln!("error: replayed setpoints differ by more than --max-difference {max} m");
            code = ExitCode::FAILURE;
        }
    }
    Ok(code)
}

/// A stored fleet that names a policy file names it relative to the original fleet file, but
/// was resolved against the temporary copy at `copy`: move it back under `base`, the
/// original's folder. A fleet that names none flies the shipped policy, as it did when
/// recorded. Recordings made before the policies were built in name `models/rpf.onnx` (the
/// default fleet's key): when that file is not there, the shipped policy of the same name
/// replays them, and the returned note says so.
fn rebase_policy(policy: &mut PolicySource, copy: &Path, base: &Path) -> Option<String> {
    let PolicySource::File(path) = policy else { return None };
    let rel = path.strip_prefix(copy.parent().unwrap_or(Path::new(""))).ok()?.to_path_buf();
    let rebased = base.join(&rel);
    let shipped = Shipped::ALL.into_iter().find(|s| rel == Path::new("models").join(s.file_name()));
    match shipped {
        Some(s) if !rebased.is_file() => {
            *policy = PolicySource::Shipped(s);
            Some(format!(
                "the recording's fleet names {}, which is not here; replaying with {s}",
                rebased.display()
            ))
        }
        _ => {
            *path = rebased;
            None
        }
    }
}

/// How long after a recording's last mocap frame, beyond `land_timeout_s`, its recorded
/// ticks are still followed, s. When the frames end the replay lands every drone itself and
/// is over within `land_timeout_s` (docs/failsafes.md, Ctrl-C); a recorded tick much later
/// would only be waited for. A minute covers the ticks a station records after Motive went
/// quiet (drones holding, then landing, as their poses go stale and lost).
const TICKS_AFTER_LAST_FRAME_S: f64 = 60.0;

/// Checks the recording's timeline before anything waits on it: the frames span at most a
/// day (a corrupt receive time would otherwise be slept towards), and recorded ticks past
/// the last frame by more than `land_timeout_s` + [`TICKS_AFTER_LAST_FRAME_S`] are dropped
/// with a warning. The ticks themselves were range-checked when the file was read.
fn timeline(
    path: &Path,
    frames: &std::collections::VecDeque<rpf_mocap::PoseFrame>,
    origin: Option<std::time::Duration>,
    mut ticks: Vec<f64>,
    recorded_speed: f64,
    land_timeout_s: f64,
) -> anyhow::Result<Vec<f64>> {
    let received = || frames.iter().map(|f| f.received);
    let (Some(first), Some(last)) = (received().min(), received().max()) else { return Ok(ticks) };
    let span = last.saturating_sub(first).as_secs_f64();
    if span > rpf_station::duration::MAX_SECONDS {
        return Err(UsageError(format!(
            "{}: its mocap frames span {span:.0} s, more than a day ({} s): a corrupt receive time?",
            path.display(),
            rpf_station::duration::MAX_SECONDS
        ))
        .into());
    }
    let origin = origin.unwrap_or(first);
    let end = last.saturating_sub(origin).as_secs_f64() * recorded_speed;
    let limit = end + land_timeout_s.max(0.0) + TICKS_AFTER_LAST_FRAME_S;
    let before = ticks.len();
    ticks.retain(|&t| t <= limit);
    if ticks.len() < before {
        eprintln!(
            "warning: {}: {} recorded ticks after t = {limit:.1} s, long after the last mocap frame at {end:.1} s, are not replayed",
            path.display(),
            before - ticks.len()
        );
    }
    Ok(ticks)
}

fn replayed_setpoints(fleet: &Fleet, setpoints: &[(f64, usize, Action)]) -> Vec<RecordedSetpoint> {
    setpoints
        .iter()
        .filter_map(|(t, i, action)| {
            let s = action.setpoint()?;
            Some(RecordedSetpoint {
                t: *t,
                drone: *i,
                name: fleet.drones[*i].name.clone(),
                hold: matches!(action, Action::Hold(..)),
                position: [s.position.x, s.position.y, s.position.z],
                yaw: s.yaw,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use std::collections::VecDeque;
    use std::time::Duration;

    use rpf_mocap::PoseFrame;

    use super::*;

    fn frames(received_s: &[u64]) -> VecDeque<PoseFrame> {
        let frame = |&s: &u64| PoseFrame {
            frame_number: 0,
            timestamp: 0.0,
            mid_exposure: None,
            server_latency: None,
            received: Duration::from_secs(s),
            models_changed: false,
            bodies: Vec::new(),
        };
        received_s.iter().map(frame).collect()
    }

    #[test]
    fn a_recorded_fleet_keeps_the_shipped_policy_and_rebases_a_named_file() {
        let copy = Path::new("/tmp/xyz/fleet.toml");
        let lab = tempfile::tempdir().unwrap();
        let base = lab.path();
        let mut shipped = PolicySource::Shipped(Shipped::Rpf);
        assert_eq!(rebase_policy(&mut shipped, copy, base), None);
        assert_eq!(shipped, PolicySource::Shipped(Shipped::Rpf));
        // A file the fleet named, next to the original fleet file.
        std::fs::create_dir_all(base.join("models")).unwrap();
        std::fs::write(base.join("models/rpf.onnx"), b"").unwrap();
        let mut named = PolicySource::File("/tmp/xyz/models/rpf.onnx".into());
        assert_eq!(rebase_policy(&mut named, copy, base), None);
        assert_eq!(named, PolicySource::File(base.join("models/rpf.onnx")));
        let mut own = PolicySource::File("/tmp/xyz/mine.onnx".into());
        assert_eq!(rebase_policy(&mut own, copy, base), None);
        assert_eq!(own, PolicySource::File(base.join("mine.onnx")));
        // An older recording replayed away from the repository: the old default, built in now.
        let mut old = PolicySource::File("/tmp/xyz/models/ppo.onnx".into());
        let note = rebase_policy(&mut old, copy, base).unwrap();
        assert_eq!(old, PolicySource::Shipped(Shipped::Ppo));
        assert!(note.contains("models/ppo.onnx") && note.contains("the shipped policy ppo.onnx"), "{note}");
        // An absolute path elsewhere stays.
        let mut absolute = PolicySource::File("/opt/policies/p.onnx".into());
        assert_eq!(rebase_policy(&mut absolute, copy, base), None);
        assert_eq!(absolute, PolicySource::File("/opt/policies/p.onnx".into()));
    }

    #[test]
    fn regression_16_ticks_long_after_the_last_frame_are_dropped_and_a_span_beyond_a_day_refused() {
        let path = Path::new("r.mcap");
        let origin = Some(Duration::from_secs(100));
        // Frames from 100 to 120 s: station time 0 to 20 s; with land_timeout_s 10, ticks up
        // to 90 s are kept.
        let kept =
            timeline(path, &frames(&[100, 110, 120]), origin, vec![0.1, 20.0, 89.0, 91.0, 8e4], 1.0, 10.0);
        assert_eq!(kept.unwrap(), [0.1, 20.0, 89.0]);
        let err = timeline(path, &frames(&[100, 100 + 86_401]), origin, vec![], 1.0, 10.0).unwrap_err();
        assert!(err.to_string().contains("r.mcap: its mocap frames span 86401 s, more than a day"), "{err}");
    }
}
