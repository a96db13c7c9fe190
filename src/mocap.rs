//! `rpf mocap`: the NatNet probe (`listen`), the simulated Motive (`serve`) and the recorder
//! (`record`). The work is done by rpf-mocap; this module parses flags and prints.

use std::collections::BTreeMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use rpf_mocap::natnet::Version;
use rpf_mocap::{
    ClientConfig, DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, Event, LiveClient, Mode,
    UpAxis,
};
use rpf_record::Recorder;
use rpf_sim::motive::{FixedScene, Impairments, MotiveConfig, SceneBody, SimMotive, spec};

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

/// How to reach the NatNet server (shared by `listen` and `record`).
#[derive(Debug, clap::Args)]
struct ConnectArgs {
    /// Motive's address: IP, or IP:PORT for a command port other than 1510.
    #[arg(long, value_name = "ADDR")]
    server: String,
    /// Local interface IP to join the multicast group on and send from (default: any).
    #[arg(long, value_name = "ADDR")]
    local: Option<IpAddr>,
    /// Motive's Transmission Type.
    #[arg(long, default_value = "multicast", value_parser = ["multicast", "unicast"])]
    mode: String,
    /// Multicast data port (Motive's Data Port).
    #[arg(long, default_value_t = DEFAULT_DATA_PORT)]
    data_port: u16,
    /// Multicast group (Motive's Multicast Interface).
    #[arg(long, default_value_t = DEFAULT_MULTICAST_GROUP)]
    group: Ipv4Addr,
    /// The stream's Up Axis; poses are printed and recorded Z-up either way.
    #[arg(long, default_value = "z", value_parser = ["y", "z"])]
    up: String,
    /// Seconds to wait for the server's answer, and then for each frame (at most an hour).
    #[arg(long, default_value_t = 5.0, value_parser = crate::bounds::f64_above(0.0, 3600.0))]
    timeout: f64,
}

#[derive(Debug, clap::Args)]
struct ListenArgs {
    #[command(flatten)]
    connect: ConnectArgs,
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
    connect: ConnectArgs,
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
    /// Frames per second (100–360).
    #[arg(long, default_value_t = 120.0)]
    rate: f64,
    /// Transmission type.
    #[arg(long, default_value = "multicast", value_parser = ["multicast", "unicast"])]
    mode: String,
    /// NatNet bitstream version.
    #[arg(long, default_value = "4.1", value_parser = ["3.0", "4.1"])]
    natnet: String,
    /// Multicast data port announced and streamed to.
    #[arg(long, default_value_t = DEFAULT_DATA_PORT)]
    data_port: u16,
    /// Multicast group.
    #[arg(long, default_value_t = DEFAULT_MULTICAST_GROUP)]
    group: Ipv4Addr,
    /// A rigid body, `NAME=X,Y,Z` in metres (Z-up); repeat for more. Streaming IDs are 1, 2, …
    /// in order. Default: one body `cf1` at 0,0,0.
    #[arg(long = "body", value_name = "NAME=X,Y,Z")]
    bodies: Vec<String>,
    /// The bodies of a fleet file instead of `--body`: every enabled drone's rigid body,
    /// standing on the floor at its start (what Motive shows before takeoff).
    #[arg(long, value_name = "FILE", conflicts_with = "bodies")]
    fleet: Option<std::path::PathBuf>,
    /// Up Axis of the stream.
    #[arg(long, default_value = "z", value_parser = ["y", "z"])]
    up: String,
    /// Gaussian position noise, standard deviation in metres (0 to 1).
    #[arg(long, default_value_t = 0.0, value_parser = crate::bounds::f32_in(0.0, 1.0))]
    noise: f32,
    /// Probability that a frame is not sent.
    #[arg(long, default_value_t = 0.0, value_parser = crate::bounds::probability())]
    loss: f64,
    /// Mid-exposure → transmit latency in milliseconds (0 to 1000).
    #[arg(long, default_value_t = 5.0, value_parser = crate::bounds::f64_in(0.0, 1000.0))]
    latency_ms: f64,
    /// Hide a body, `NAME=FROM-UNTIL` in seconds since start; repeatable.
    #[arg(long = "occlude", value_name = "NAME=FROM-UNTIL")]
    occlusions: Vec<String>,
    /// Seed of the noise and loss.
    #[arg(long, default_value_t = 0)]
    seed: u64,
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

fn mode(name: &str) -> Mode {
    if name == "unicast" { Mode::Unicast } else { Mode::Multicast }
}

fn up_axis(name: &str) -> UpAxis {
    if name == "y" { UpAxis::Y } else { UpAxis::Z }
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

impl ConnectArgs {
    fn config(&self) -> Result<ClientConfig, UsageError> {
        let server = match self.server.parse::<SocketAddr>() {
            Ok(a) => a,
            Err(_) => SocketAddr::new(
                self.server
                    .parse()
                    .map_err(|_| UsageError(format!("--server {}: not an IP or IP:PORT", self.server)))?,
                DEFAULT_COMMAND_PORT,
            ),
        };
        let mut config = ClientConfig::new(server, mode(&self.mode));
        if let Some(local) = self.local {
            config.local = local;
        }
        config.data_port = self.data_port;
        config.multicast_group = self.group;
        config.session.up_axis = up_axis(&self.up);
        Ok(config)
    }

    async fn connect(&self) -> anyhow::Result<LiveClient> {
        let config = self.config()?;
        let wait = seconds("--timeout", self.timeout)?;
        let client = LiveClient::connect(config, wait)
            .await
            .with_context(|| format!("connecting to {}", self.server))?;
        Ok(client)
    }
}

async fn listen(args: &ListenArgs) -> anyhow::Result<ExitCode> {
    let mut client = args.connect.connect().await?;
    let say = |line: String| if args.json { eprintln!("{line}") } else { println!("{line}") };
    say(client.session().describe_server());
    let wait = seconds("--timeout", args.connect.timeout)?;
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
    let config = args.connect.config()?;
    let wait = seconds("--timeout", args.connect.timeout)?;
    let mut metadata = BTreeMap::new();
    metadata.insert("server".to_string(), config.session.server.to_string());
    metadata.insert("mode".to_string(), args.connect.mode.clone());
    metadata.insert("up_axis_of_stream".to_string(), args.connect.up.clone());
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

async fn serve(args: &ServeArgs) -> anyhow::Result<ExitCode> {
    let version = if args.natnet == "3.0" { Version::new(3, 0, 0, 0) } else { Version::V4_1 };
    let mut bodies = Vec::new();
    for (i, body) in args.bodies.iter().enumerate() {
        bodies.push(spec::body(body, i as i32 + 1).map_err(|e| UsageError(e.to_string()))?);
    }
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
    let occlusions = args
        .occlusions
        .iter()
        .map(|o| spec::occlusion(o, &bodies).map_err(|e| UsageError(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let mut config = MotiveConfig::new(version, args.rate, mode(&args.mode));
    config.data_port = args.data_port;
    config.multicast_group = args.group;
    config.up_axis = up_axis(&args.up);
    config.impairments = Impairments {
        position_noise: args.noise,
        occlusions,
        loss: args.loss,
        latency: seconds("--latency-ms", args.latency_ms / 1e3)?,
        seed: args.seed,
    };
    let names: Vec<String> = bodies.iter().map(|b| format!("{} ({})", b.name, b.id)).collect();
    let sim = SimMotive::spawn(config, FixedScene(bodies), args.bind)
        .await
        .map_err(|e| motive_start_error(e, args.bind))?;
    let transport = match mode(&args.mode) {
        Mode::Multicast => format!("multicast to {}:{}", args.group, args.data_port),
        Mode::Unicast => "unicast".to_string(),
    };
    eprintln!(
        "simulated Motive on {}: NatNet {version}, {} Hz, {transport}; bodies: {}",
        sim.command_addr(),
        args.rate,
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
