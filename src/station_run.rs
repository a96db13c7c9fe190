//! What `rpf fly`, `rpf sim` and `rpf replay` share on the command line: the recording,
//! the summary files, the time limit, the signals, and how a run's outcome becomes output
//! and an exit code.
//!
//! Exit codes: 0 every enabled drone arrived and landed without a collision; 1 the flight
//! ended otherwise (a refusal, a failsafe landing, a lost link, an emergency stop) or failed;
//! 2 bad input; 130 the operator stopped it (Ctrl-C or SIGTERM) and every drone landed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use rpf::runtime::{Options, Outcome, Signal, StatusMode};
use rpf_station::Fleet;
use tokio::sync::mpsc;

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
        let fleet_text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        if let Some(limit) = self.time_limit
            && !(limit.is_finite() && limit > 0.0)
        {
            return Err(
                UsageError(format!("--time-limit {limit}: must be a positive number of seconds")).into()
            );
        }
        let record = if self.no_record {
            None
        } else {
            Some(self.record.clone().unwrap_or_else(|| {
                let secs = rpf_mocap::now().as_secs();
                PathBuf::from("recordings").join(format!("{command}-{secs}.mcap"))
            }))
        };
        Ok(Options {
            fleet,
            fleet_text,
            fleet_origin: path.display().to_string(),
            record,
            status: if self.quiet { StatusMode::Quiet } else { StatusMode::detect() },
            bench,
            time_limit: self.time_limit,
            latency: None,
            speed: 1.0,
            clock: rpf_mocap::Clock::system(),
            panic_tasks: Vec::new(),
            live: (!self.no_live)
                .then_some(rpf::runtime::LiveSetup { addr: self.live, remote_control: self.live_control }),
        })
    }

    /// Prints the outcome, writes the summary files, and gives the exit code.
    pub fn report(&self, outcome: &Outcome) -> anyhow::Result<ExitCode> {
        println!("{}", outcome.summary);
        let plot = self.plot.clone().or_else(|| outcome.recording.as_ref().map(|r| r.with_extension("svg")));
        if let (Some(path), Some(svg)) = (&plot, &outcome.svg) {
            std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
            println!("trajectories: {}", path.display());
        }
        if let Some(path) = &self.summary {
            let json = serde_json::to_string_pretty(&outcome.summary).context("summary as JSON")?;
            std::fs::write(path, json + "\n").with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(exit_code(outcome))
    }
}

/// The documented exit code of a run (module docs).
pub fn exit_code(outcome: &Outcome) -> ExitCode {
    if outcome.success() {
        ExitCode::SUCCESS
    } else if outcome.stopped && !outcome.emergency && outcome.on_the_ground {
        ExitCode::from(130)
    } else {
        ExitCode::FAILURE
    }
}

/// Ctrl-C and SIGTERM as [`Signal::Stop`]s, for as long as the run lasts.
pub fn signals() -> mpsc::UnboundedReceiver<Signal> {
    let (tx, rx) = mpsc::unbounded_channel();
    tokio::spawn(async move {
        #[cfg(unix)]
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        loop {
            #[cfg(unix)]
            let terminate = async {
                match term.as_mut() {
                    Some(t) => {
                        t.recv().await;
                    }
                    None => std::future::pending::<()>().await,
                }
            };
            #[cfg(not(unix))]
            let terminate = std::future::pending::<()>();
            tokio::select! {
                r = tokio::signal::ctrl_c() => if r.is_err() { return },
                () = terminate => {}
            }
            if tx.send(Signal::Stop).is_err() {
                return;
            }
        }
    });
    rx
}

/// The fleet at `path`, as a usage error when it does not check.
pub fn load_fleet(path: &Path) -> anyhow::Result<Fleet> {
    Fleet::load(path).map_err(|e| UsageError(e.to_string()).into())
}

/// The planner the fleet configures (the policy is loaded here).
pub fn planning(fleet: &Fleet) -> anyhow::Result<rpf_station::Planning> {
    rpf_station::Planning::new(fleet).map_err(|e| UsageError(format!("[planner]: {e}")).into())
}

/// A multi-threaded runtime for the station (the recorder and the links run beside it).
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime")
}
