//! `rpf export RECORDING --csv DIR`: a flight recording as CSV files (rpf-record's
//! `export_csv` writes them; docs/recording.md): the recording, its fleet file and its mocap
//! frames read here, and what was written said.

use std::path::PathBuf;
use std::process::ExitCode;

use rpf::recording::FlightRecord;
use rpf::runtime::{errln, outln};
use rpf_fleet::Fleet;
use rpf_mocap::PoseFrame;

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

/// Exports and says what was written.
pub fn run(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let recording = &args.recording;
    let usage = |e: &dyn std::fmt::Display| UsageError(e.to_string());
    let record = FlightRecord::read(recording).map_err(|e| usage(&e))?;
    if let Some(why) = &record.truncated {
        errln!("warning: {} is cut short ({why}); exporting what it holds", recording.display());
    }
    let text = record.fleet_text.as_deref().ok_or_else(|| {
        UsageError(format!(
            "{}: no fleet file stored in it: not a flight recording of rpf",
            recording.display()
        ))
    })?;
    let fleet = Fleet::from_toml(text, "the recording's fleet").map_err(|e| usage(&e))?;
    // Every frame, from the datagrams (a recording keeps the decoded views thinned).
    let frames: Vec<PoseFrame> = rpf::recording::read_mocap(recording, rpf::runtime::up_axis(&fleet))
        .map_err(|e| usage(&e))?
        .collect();
    let e = rpf::recording::export_csv(&record, &fleet, &frames, &args.csv)?;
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
