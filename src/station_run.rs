//! What `rpf fly`, `rpf sim` and `rpf replay` share on the command line: the recording,
//! the summary files, the time limit, and how a run's outcome becomes output
//! and an exit code.
//!
//! Exit codes: 0 every enabled drone arrived and landed without a collision; 1 the flight
//! ended otherwise (a refusal, a failsafe landing, a lost link, an emergency stop) or failed;
//! 2 bad input; 128 + the signal's number when a signal stopped it and every drone landed:
//! 130 Ctrl-C (SIGINT, or the live view's land all), 143 SIGTERM, 129 SIGHUP, 131 SIGQUIT.
//!
//! Everything printed goes through rpf-runtime's terminal queues: a terminal that does not
//! read, or a pipe closed early (`rpf sim | head -1`), loses lines (counted), never the
//! flight, the summary files or the exit code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use rpf::runtime::{Options, Outcome, StatusMode, StopSignal};
use rpf::runtime::{errln, outln};
use rpf_fleet::Fleet;

use crate::UsageError;

/// Options of every command that flies.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Record the flight to this MCAP file (default: recordings/<command>-<time>.mcap).
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "no_record")]
    record: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    no_record: bool,
    /// Write the summary's figures to this JSON file.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Write the trajectories' plot here (default: next to the recording, as .svg).
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Land every drone after this many seconds (at most a day).
    #[arg(long, value_name = "S", value_parser = crate::bounds::f64_above(0.0, crate::bounds::MAX_SECONDS))]
    time_limit: Option<f64>,
    /// Only warnings and the summary.
    #[arg(long, short)]
    quiet: bool,
    /// Serve the live view (Foxglove WebSocket) on this address; port 0 picks a free one
    /// (docs/live.md). A busy port is a warning: the flight goes on without the view.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765", conflicts_with = "no_live")]
    live: std::net::SocketAddr,
    /// Do not serve the live view (a recording still holds its channels).
    #[arg(long)]
    no_live: bool,
    /// Take goals and commands from the live view on an address other than loopback. The
    /// protocol has no authentication: anyone who reaches the port can then steer the fleet
    /// (docs/live.md, "Control").
    #[arg(long)]
    live_control: bool,
}

impl RunArgs {
    /// The station's options for `fleet` read from `path`.
    pub fn options(&self, command: &str, fleet: Fleet, path: &Path, bench: bool) -> anyhow::Result<Options> {
        let fleet_text = rpf_fleet::read_fleet_text(path)?;
        // --time-limit is in (0, a day] as clap reads it (crate::bounds).
        let record = if self.no_record {
            None
        } else {
            Some(self.record.clone().unwrap_or_else(|| {
                let secs = rpf_mocap::now().as_secs();
                PathBuf::from("recordings").join(format!("{command}-{secs}.mcap"))
            }))
        };
        Ok(Options {
            fleet_text,
            fleet_origin: path.display().to_string(),
            record,
            status: if self.quiet { StatusMode::Quiet } else { StatusMode::detect() },
            bench,
            time_limit: self.time_limit,
            live: (!self.no_live)
                .then_some(rpf::runtime::LiveSetup { addr: self.live, remote_control: self.live_control }),
            ..Options::new(fleet)
        })
    }

    /// Writes the summary files, prints the outcome, and gives the exit code. The files come
    /// first, so that a terminal that does not read cannot cost them; a file that cannot be
    /// written is an error line and exit 1 (unless the run already failed), never the others
    /// lost.
    pub fn report(&self, outcome: &Outcome) -> anyhow::Result<ExitCode> {
        let mut failed = false;
        let mut written = |path: &Path, what: &str, result: anyhow::Result<()>| match result {
            Ok(()) => true,
            Err(e) => {
                errln!("error: writing the {what} {}: {e:#}", path.display());
                failed = true;
                false
            }
        };
        let plot = self.plot.clone().or_else(|| outcome.recording.as_ref().map(|r| r.with_extension("svg")));
        let plot = match (&plot, &outcome.svg) {
            (Some(path), Some(svg)) => {
                written(path, "trajectory plot", std::fs::write(path, svg).map_err(Into::into))
                    .then_some(path)
            }
            _ => None,
        };
        if let Some(path) = &self.summary {
            let json = outcome.summary_json().context("summary as JSON").map(|j| j + "\n");
            written(path, "summary", json.and_then(|j| std::fs::write(path, j).map_err(Into::into)));
        }
        outln!("{}{}", outcome.summary, outcome.health);
        if let Some(path) = plot {
            outln!("trajectories: {}", path.display());
        }
        // The recording asked for is missing: the run did not do all it was told to.
        failed |= outcome.health.recording_error.is_some();
        let code = exit_code(outcome);
        Ok(if failed && code == ExitCode::SUCCESS { ExitCode::FAILURE } else { code })
    }
}

/// The documented exit code of a run (module docs).
pub fn exit_code(outcome: &Outcome) -> ExitCode {
    if outcome.success() {
        ExitCode::SUCCESS
    } else if outcome.stopped && !outcome.emergency && outcome.on_the_ground {
        ExitCode::from(128 + outcome.signal.map_or(2, StopSignal::number))
    } else {
        ExitCode::FAILURE
    }
}

/// The fleet at `path`, as a usage error when it does not check.
pub fn load_fleet(path: &Path) -> anyhow::Result<Fleet> {
    Fleet::load(path).map_err(|e| UsageError(e.to_string()).into())
}

/// The planner the fleet configures. Its policy is loaded here, where the fleet file was
/// read, and cross-checked against tract (rpf-policy): the station's core only flies it.
pub fn planning(fleet: &Fleet) -> anyhow::Result<rpf_station::Planning> {
    let usage = |e: &dyn std::fmt::Display| UsageError(format!("[planner]: {e}"));
    let policy =
        rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).map_err(|e| usage(&e))?;
    rpf_station::Planning::new(fleet, policy).map_err(|e| usage(&e).into())
}

/// The runtime of a dry run: one thread, on tokio's paused clock, which is the dry run's
/// simulated time (`rpf_sim::dryrun::DryRunClock::simulated`): it moves only when every task
/// waits on a timer, so the flight is the same however busy the machine is, and one thread
/// runs the tasks in the same order every time.
pub fn simulated_runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()
        .context("tokio runtime")
}

/// A multi-threaded runtime for the station (the recorder and the links run beside it).
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime")
}
