//! `rpf export RECORDING --csv DIR`: a flight recording as CSV files for spreadsheets,
//! MATLAB and pandas: for each drone of the recorded fleet a folder `DIR/<drone>/` with
//! `poses.csv` (every mocap frame, decoded again from the recorded NatNet datagrams, as
//! `rpf replay` does), `setpoints.csv` and `events.csv`; and `DIR/events.csv` with every
//! event, fleet-wide ones included. Times are station seconds (`t_s`, the recording's clock
//! origin at 0), as in the recording's own channels.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use rpf::recording::{FlightRecord, RecordedEvent};
use rpf::runtime::outln;
use rpf_mocap::PoseFrame;
use rpf_station::{Drone, Fleet, RigidBody};

use crate::UsageError;

/// Arguments of `rpf export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The flight recording (`.mcap`, as `rpf fly`, `rpf sim` and `rpf replay` write).
    recording: PathBuf,
    /// The folder to write the CSV files into; created if it does not exist.
    #[arg(long, value_name = "DIR")]
    csv: PathBuf,
}

/// What was written, for the summary line and the tests.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Exported {
    /// Pose rows, over all drones.
    pub poses: usize,
    /// Setpoint rows.
    pub setpoints: usize,
    /// Event rows of `events.csv`.
    pub events: usize,
    /// Drones (folders).
    pub drones: usize,
}

/// Exports and says what was written.
pub fn run(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let e = export(&args.recording, &args.csv)?;
    outln!(
        "wrote {}: {} drones, {} poses, {} setpoints, {} events",
        args.csv.display(),
        e.drones,
        e.poses,
        e.setpoints,
        e.events
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes the CSV files of `recording` into `dir`.
pub fn export(recording: &Path, dir: &Path) -> anyhow::Result<Exported> {
    let record = FlightRecord::read(recording).map_err(|e| UsageError(e.to_string()))?;
    if let Some(why) = &record.truncated {
        rpf::runtime::errln!(
            "warning: {} is cut short ({why}); exporting what it holds",
            recording.display()
        );
    }
    let text = record.fleet_text.as_deref().ok_or_else(|| {
        UsageError(format!(
            "{}: no fleet file stored in it: not a flight recording of rpf",
            recording.display()
        ))
    })?;
    let fleet = Fleet::from_toml(text, "the recording's fleet").map_err(|e| UsageError(e.to_string()))?;
    // Every frame, from the datagrams (a recording keeps the decoded views thinned).
    let frames: Vec<PoseFrame> = rpf::recording::read_mocap(recording, rpf::runtime::up_axis(&fleet))
        .map_err(|e| UsageError(e.to_string()))?
        .collect();
    let origin = record.clock_origin.or_else(|| frames.first().map(|f| f.received)).unwrap_or_default();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut out = Exported::default();
    for (index, drone) in fleet.drones.iter().enumerate() {
        let folder = dir.join(&drone.name);
        std::fs::create_dir_all(&folder).with_context(|| format!("creating {}", folder.display()))?;
        out.poses += write_poses(&folder.join("poses.csv"), drone, &frames, origin)?;
        out.setpoints += write_setpoints(&folder.join("setpoints.csv"), &record, index)?;
        let mine: Vec<&RecordedEvent> =
            record.events.iter().filter(|e| e.drone.as_deref() == Some(drone.name.as_str())).collect();
        write_events(&folder.join("events.csv"), &mine)?;
        out.drones += 1;
    }
    let all: Vec<&RecordedEvent> = record.events.iter().collect();
    out.events = write_events(&dir.join("events.csv"), &all)?;
    Ok(out)
}

fn writer(path: &Path) -> anyhow::Result<csv::Writer<std::fs::File>> {
    csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))
}

fn finish(mut w: csv::Writer<std::fs::File>, path: &Path) -> anyhow::Result<()> {
    w.flush().with_context(|| format!("writing {}", path.display()))
}

/// Whether `body` (id, name) is the drone's rigid body, as the station matches them.
fn is_body_of(drone: &Drone, id: i32, name: Option<&str>) -> bool {
    match &drone.rigid_body {
        RigidBody::Name(n) => name == Some(n.as_str()),
        RigidBody::Id(i) => id == *i,
    }
}

/// Seconds of station time at receive time `at`.
fn station_s(at: Duration, origin: Duration) -> f64 {
    if at >= origin { (at - origin).as_secs_f64() } else { -(origin - at).as_secs_f64() }
}

fn write_poses(path: &Path, drone: &Drone, frames: &[PoseFrame], origin: Duration) -> anyhow::Result<usize> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| anyhow::Error::new(e).context(format!("writing {}", path.display()));
    w.write_record(["t_s", "frame", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "tracked"]).map_err(e)?;
    let mut rows = 0;
    for f in frames {
        let Some(b) = f.bodies.iter().find(|b| is_body_of(drone, b.id, b.name.as_deref())) else { continue };
        let [x, y, z] = b.position;
        let [qx, qy, qz, qw] = b.orientation;
        w.write_record([
            format!("{:.6}", station_s(f.received, origin)),
            f.frame_number.to_string(),
            x.to_string(),
            y.to_string(),
            z.to_string(),
            qx.to_string(),
            qy.to_string(),
            qz.to_string(),
            qw.to_string(),
            u8::from(b.valid).to_string(),
        ])
        .map_err(e)?;
        rows += 1;
    }
    finish(w, path)?;
    Ok(rows)
}

fn write_setpoints(path: &Path, record: &FlightRecord, drone: usize) -> anyhow::Result<usize> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| anyhow::Error::new(e).context(format!("writing {}", path.display()));
    w.write_record(["t_s", "kind", "x_m", "y_m", "z_m", "yaw_rad"]).map_err(e)?;
    let mut rows = 0;
    for s in record.setpoints.iter().filter(|s| s.drone == drone) {
        let [x, y, z] = s.position;
        let kind = if s.hold { "hold" } else { "fly" };
        // Rust's shortest round-trip form: each number reads back to the recorded f64.
        w.write_record([
            s.t.to_string(),
            kind.to_owned(),
            x.to_string(),
            y.to_string(),
            z.to_string(),
            s.yaw.to_string(),
        ])
        .map_err(e)?;
        rows += 1;
    }
    finish(w, path)?;
    Ok(rows)
}

fn write_events(path: &Path, events: &[&RecordedEvent]) -> anyhow::Result<usize> {
    let mut w = writer(path)?;
    let e = |e: csv::Error| anyhow::Error::new(e).context(format!("writing {}", path.display()));
    w.write_record(["t_s", "kind", "drone", "text"]).map_err(e)?;
    for ev in events {
        w.write_record([
            ev.t.to_string(),
            ev.kind.clone(),
            ev.drone.clone().unwrap_or_default(),
            ev.text.clone(),
        ])
        .map_err(e)?;
    }
    finish(w, path)?;
    Ok(events.len())
}
