//! `rpf mocap`: the NatNet probe (`listen`), the simulated Motive (`serve`) and the recorder
//! (`record`). The work is done by rpf-mocap; this module parses flags and prints.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use rpf_mocap::{ClientFlags, Event, LiveClient, Mode};
use rpf_record::Recorder;
use rpf_sim::motive::{FixedScene, MotiveFlags, SceneBody, SimMotive};

use crate::UsageError;

/// Arguments of `rpf mocap`.
#[derive(Debug, clap::Args)]
pub struct MocapArgs {
    #[command(subcommand)]
    command: MocapCommand,
}

#[derive(Debug, clap::Subcommand)]
enum MocapCommand {
    /// Connect to Motive (or a simulated one), print the server and its bodies, then frames.
    Listen(ListenArgs),
    /// Run a simulated Motive streaming a fixed scene.
    Serve(ServeArgs),
    /// Record a live NatNet stream to an MCAP file (raw datagrams and decoded poses).
    Record(RecordArgs),
}

#[derive(Debug, clap::Args)]
struct ListenArgs {
    #[command(flatten)]
    connect: ClientFlags,
    /// Stop after this many frames (default: run until interrupted).
    #[arg(long)]
    count: Option<u64>,
    /// One JSON object per frame on stdout (`frame, t, bodies:[{id,name,pos,quat,valid}]`,
    /// plus receive time, latency and marker error); server and bodies go to stderr.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct RecordArgs {
    #[command(flatten)]
    connect: ClientFlags,
    /// The MCAP file to write (see docs/recording.md).
    #[arg(long, value_name = "FILE.mcap")]
    out: PathBuf,
    /// Stop after this many frames (default: run until interrupted).
    #[arg(long)]
    count: Option<u64>,
}

#[derive(Debug, clap::Args)]
struct ServeArgs {
    /// Command address to answer on.
    #[arg(long, default_value = "127.0.0.1:1510", value_name = "ADDR")]
    bind: SocketAddr,
    #[command(flatten)]
    motive: MotiveFlags,
    /// The bodies of a fleet file instead of `--body`: every enabled drone's rigid body,
    /// standing on the floor at its start (what Motive shows before takeoff).
    #[arg(long, value_name = "FILE", conflicts_with = "bodies")]
    fleet: Option<std::path::PathBuf>,
    /// Stop after this many seconds (default: run until interrupted); at most a day.
    #[arg(long, value_parser = crate::bounds::seconds())]
    duration: Option<f64>,
}

/// Runs `rpf mocap …`.
pub fn run(args: &MocapArgs) -> anyhow::Result<ExitCode> {
    let runtime =
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    runtime.block_on(async {
        match &args.command {
            MocapCommand::Listen(a) => listen(a).await,
            MocapCommand::Serve(a) => serve(a).await,
            MocapCommand::Record(a) => record(a).await,
        }
    })
}

/// Why a simulated Motive did not start on `addr`: a setting it refuses is a usage error.
pub fn motive_start_error(e: rpf_mocap::MocapError, addr: SocketAddr) -> anyhow::Error {
    match e {
        rpf_mocap::MocapError::Config(why) => UsageError(why).into(),
        other => anyhow::Error::new(other).context(format!("starting the simulated Motive on {addr}")),
    }
}

fn seconds(flag: &str, s: f64) -> Result<Duration, UsageError> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| UsageError(format!("{flag} must be a non-negative number of seconds")))
}

/// Connects as `flags` say, waiting for the server's answer.
async fn connect(flags: &ClientFlags) -> anyhow::Result<LiveClient> {
    let config = flags.config().map_err(|e| UsageError(e.to_string()))?;
    LiveClient::connect(config, flags.wait()).await.with_context(|| format!("connecting to {}", flags.server))
}

async fn listen(args: &ListenArgs) -> anyhow::Result<ExitCode> {
    let mut client = connect(&args.connect).await?;
    let say = |line: String| if args.json { eprintln!("{line}") } else { println!("{line}") };
    say(client.session().describe_server());
    let wait = args.connect.wait();
    let mut frames = 0;
    while args.count.is_none_or(|n| frames < n) {
        let event = tokio::select! {
            e = tokio::time::timeout(wait, client.next_event()) => e.map_err(|_| anyhow::anyhow!("no data from {} for {wait:?}", args.connect.server))??,
            _ = tokio::signal::ctrl_c() => break,
        };
        match event {
            Event::Models(_) => say(client.session().describe_bodies()),
            Event::Frame(f) => {
                frames += 1;
                if args.json { println!("{}", f.to_json()) } else { println!("{f}") }
            }
            _ => {}
        }
    }
    eprintln!("{}", client.session().describe_counts());
    Ok(ExitCode::SUCCESS)
}

async fn record(args: &RecordArgs) -> anyhow::Result<ExitCode> {
    let config = args.connect.config().map_err(|e| UsageError(e.to_string()))?;
    let wait = args.connect.wait();
    let mut metadata = BTreeMap::new();
    metadata.insert("server".to_string(), config.session.server.to_string());
    metadata.insert("mode".to_string(), value_name(args.connect.mode));
    metadata.insert("up_axis_of_stream".to_string(), value_name(args.connect.up));
    let recorder =
        Recorder::create(&args.out, &metadata).with_context(|| format!("creating {}", args.out.display()))?;
    // Open without waiting, so SERVERINFO and MODELDEF are recorded too: a replay needs them.
    let mut client = LiveClient::open(config).await?;
    let stop = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    let print = |event: &Event, client: &LiveClient| match event {
        Event::Connected(_) => eprintln!("{}", client.session().describe_server()),
        Event::Models(_) => eprintln!("{}", client.session().describe_bodies()),
        _ => {}
    };
    let (_, failed) = rpf_record::record_live(&mut client, recorder, args.count, wait, stop, print)
        .await
        .with_context(|| format!("finishing {}", args.out.display()))?;
    eprintln!("{}; wrote {}", client.session().describe_counts(), args.out.display());
    match failed {
        Some(rpf_record::LiveRecordError::Silent { wait }) => {
            Err(anyhow::anyhow!("no data from {} for {wait:?}", args.connect.server))
        }
        Some(e) => Err(e.into()),
        None => Ok(ExitCode::SUCCESS),
    }
}

/// A setting as its flag spells it (`multicast`, `z`).
fn value_name(value: impl clap::ValueEnum) -> String {
    value.to_possible_value().map(|v| v.get_name().to_owned()).unwrap_or_default()
}

async fn serve(args: &ServeArgs) -> anyhow::Result<ExitCode> {
    let mut bodies = args.motive.bodies().map_err(|e| UsageError(e.to_string()))?;
    if let Some(path) = &args.fleet {
        let fleet = rpf_fleet::Fleet::load(path).map_err(|e| UsageError(e.to_string()))?;
        for (i, d) in fleet.enabled().enumerate() {
            let (id, name) = rpf::dryrun::body_of(i, d);
            bodies.push(SceneBody::at(id, name, [d.start.x as f32, d.start.y as f32, 0.0]));
        }
    }
    if bodies.is_empty() {
        bodies.push(SceneBody::at(1, "cf1", [0.0, 0.0, 0.0]));
    }
    let config = args.motive.config(&bodies).map_err(|e| UsageError(e.to_string()))?;
    let version = config.version;
    let transport = match config.mode {
        Mode::Multicast => format!("multicast to {}:{}", config.multicast_group, config.data_port),
        Mode::Unicast => "unicast".to_string(),
    };
    let names: Vec<String> = bodies.iter().map(|b| format!("{} ({})", b.name, b.id)).collect();
    let sim = SimMotive::spawn(config, FixedScene(bodies), args.bind)
        .await
        .map_err(|e| motive_start_error(e, args.bind))?;
    eprintln!(
        "simulated Motive on {}: NatNet {version}, {} Hz, {transport}; bodies: {}",
        sim.command_addr(),
        args.motive.rate,
        names.join(", ")
    );
    match args.duration {
        Some(d) => {
            let d = seconds("--duration", d)?;
            tokio::select! { () = tokio::time::sleep(d) => {}, _ = tokio::signal::ctrl_c() => {} }
        }
        None => tokio::signal::ctrl_c().await.context("waiting for Ctrl-C")?,
    }
    let c = sim.counters();
    eprintln!(
        "{} frames, {} lost on purpose, {} datagrams sent, {} connects",
        c.frames, c.lost, c.sent, c.connects
    );
    Ok(ExitCode::SUCCESS)
}
