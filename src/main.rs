//! `rpf`: the one command of the rpf ground station.
//!
//! The binary only wires the crates: `rpf-planner` plans, `rpf-sim` simulates,
//! `rpf-train` trains, `rpf-mocap` speaks NatNet, `rpf-link` speaks CRTP, `rpf-station` reads and checks the fleet
//! file, and each subcommand is a module here. Exit codes: 0 success, 1 failure while running, 2 bad
//! usage or bad input (a scenario, a policy file).
#![forbid(unsafe_code)]

mod bounds;
mod check;
mod doctor;
mod eval;
mod export;
mod fly;
mod init;
mod layout;
mod mocap;
mod replay;
mod sim;
mod sim_bench;
mod station_run;
mod train;

use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use rpf::runtime::terminal;

/// Fly Crazyflie fleets with the reinforced potential field planner.
#[derive(Debug, Parser)]
#[command(name = "rpf", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands. Built once per process from the command line, so the size difference
/// between `sim`'s many flags and the others costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
enum Command {
    /// Write the commented default fleet file, DIR/fleet.toml, to start from.
    Init(init::InitArgs),
    /// Validate a fleet file without flying; exits 2 on any error.
    Check(check::CheckArgs),
    /// Run the paper's scenarios with each planner and write metrics, tables and plots.
    Eval(eval::EvalArgs),
    /// Train the RPF policy (or the vanilla PPO baseline) with PPO.
    Train(train::TrainArgs),
    /// Motion capture: probe a NatNet server, run a simulated Motive, record to MCAP.
    Mocap(mocap::MocapArgs),
    /// Fly the fleet: Motive's poses, the Crazyradios, the planner; Ctrl-C lands all.
    Fly(fly::FlyArgs),
    /// The dry run: the same station flying simulated Crazyflies under a simulated Motive.
    Sim(sim::SimArgs),
    /// Drive the station from recorded poses (MCAP, pcapng, Motive CSV).
    Replay(replay::ReplayArgs),
    /// Check a lab before its first flight: radios, drones and firmware, Motive and bodies.
    Doctor(doctor::DoctorArgs),
    /// Write the Foxglove layout of the live view for the fleet's drones.
    Layout(layout::LayoutArgs),
    /// Export a flight recording as CSV: per-drone poses, setpoints and events.
    Export(export::ExportArgs),
}

/// A failure the user can fix by changing the input; exits with code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(String);

/// How long rpf waits, on its way out, for a terminal or pipe to take what is queued for it:
/// one that does not read (Ctrl-S, a pipe nobody reads) loses the rest, not the exit.
const EXIT_FLUSH: Duration = Duration::from_secs(3);

fn main() -> ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        // The Foxglove SDK logs each client and the server's start and stop at info: rpf says
        // what matters of those itself (`live view: ws://…`).
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,foxglove=warn"));
    // Log lines are queued, never written by whoever logs (the station loop, a drone task):
    // a terminal that stops reading drops and counts them instead (rpf_runtime::terminal).
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(|| terminal::stderr().writer())
        .with_ansi(console::Term::stderr().is_term())
        .with_target(false)
        .init();
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| panic_message(info, &default_hook)));
    let code = match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            rpf::runtime::errln!("error: {e:#}");
            if e.downcast_ref::<UsageError>().is_some() { ExitCode::from(2) } else { ExitCode::FAILURE }
        }
    };
    terminal::flush(EXIT_FLUSH);
    code
}

/// A panic's message through the stderr queue, so a panicking drone task never blocks its
/// worker thread on a terminal that does not read; a panic of the main thread, which ends
/// rpf, waits a little for it to be written. Backtraces are the default hook's.
fn panic_message(
    info: &std::panic::PanicHookInfo<'_>,
    default_hook: &(dyn Fn(&std::panic::PanicHookInfo<'_>) + Send + Sync),
) {
    if std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0") {
        return default_hook(info);
    }
    let thread = std::thread::current();
    let name = thread.name().unwrap_or("<unnamed>");
    rpf::runtime::errln!("thread '{name}' {info}");
    if name == "main" {
        terminal::flush(EXIT_FLUSH);
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Init(args) => init::run(&args),
        Command::Check(args) => check::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Mocap(args) => mocap::run(&args),
        Command::Fly(args) => fly::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Doctor(args) => doctor::run(&args),
        Command::Layout(args) => layout::run(&args),
        Command::Export(args) => export::run(&args),
    }
}
