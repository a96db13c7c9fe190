//! How a station run is set up: the fleet and its sinks ([`Options`]), where poses come
//! from ([`Poses`]), and the operator's signals.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::Duration;

use rpf_mocap::{LiveClient, PoseFrame};
use rpf_station::Fleet;

use super::drone;
use super::output::StatusMode;

/// What the operator did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// A signal that ends the session: land all (a second one, of any kind, is an
    /// emergency stop).
    Stop(StopSignal),
}

/// The signals that end a session, each of which lands the fleet first (the flight's:
/// [`rpf_station::Flight::handle_signal`]).
pub use rpf_station::StopSignal;

/// The up axis `[mocap]` says Motive streams, in rpf-mocap's terms.
pub fn up_axis(fleet: &Fleet) -> rpf_mocap::UpAxis {
    match fleet.mocap.up_axis {
        rpf_station::UpAxis::Z => rpf_mocap::UpAxis::Z,
        rpf_station::UpAxis::Y => rpf_mocap::UpAxis::Y,
    }
}

/// The transmission `[mocap]` says Motive uses, in rpf-mocap's terms.
pub fn mode(fleet: &Fleet) -> rpf_mocap::Mode {
    match fleet.mocap.transmission {
        rpf_station::Transmission::Multicast => rpf_mocap::Mode::Multicast,
        rpf_station::Transmission::Unicast => rpf_mocap::Mode::Unicast,
    }
}

/// The NatNet client `[mocap]` describes: Motive's command address, the interface to join
/// on, its data port, group, transmission and up axis.
pub fn natnet_client_config(fleet: &Fleet) -> rpf_mocap::ClientConfig {
    let m = &fleet.mocap;
    let server = std::net::SocketAddr::new(m.server, m.command_port);
    let mut config = rpf_mocap::ClientConfig::new(server, mode(fleet));
    config.local = m.local_interface;
    config.data_port = m.data_port;
    config.multicast_group = m.multicast_group;
    config.session.up_axis = up_axis(fleet);
    config
}

/// How a station run is set up.
pub struct Options {
    /// The fleet.
    pub fleet: Fleet,
    /// The fleet file's text and name, kept in the recording.
    pub fleet_text: String,
    /// The fleet file's name.
    pub fleet_origin: String,
    /// Where to record the flight, if anywhere.
    pub record: Option<PathBuf>,
    /// How to show progress.
    pub status: StatusMode,
    /// Bench mode: drones are never armed (see [`drone::DroneConfig::bench`]).
    pub bench: bool,
    /// Land all once the flight has lasted this long, s (a bound for unattended runs).
    pub time_limit: Option<f64>,
    /// Note every external pose's datagram-to-CRTP latency here (`rpf sim --bench`).
    pub latency: Option<drone::LatencyProbe>,
    /// Station seconds per second of [`Self::clock`]: 1 (recordings made by sped-up dry runs
    /// before simulated time have another, which their replays read).
    pub speed: f64,
    /// The clock the station reads (and the NatNet client of [`Poses::Live`] must stamp its
    /// datagrams with): the system's, or a dry run's simulated time
    /// (`rpf_sim::dryrun::DryRunClock::mocap`).
    pub clock: rpf_mocap::Clock,
    /// `Some` when [`Self::clock`] is simulated time (a dry run on tokio's paused clock): how
    /// fast to pace it against the wall clock. Then the recorder waits for the disk instead
    /// of dropping, since waiting costs the simulated flight no time (docs/station.md).
    pub simulated: Option<crate::DryRunSpeed>,
    /// Injected faults: (drone, station time) at which that drone's task panics
    /// (`rpf sim --panic-task`); empty outside tests of the supervisor.
    pub panic_tasks: Vec<(usize, f64)>,
    /// Serve the live view here (`--live`; `None`: `--no-live`).
    pub live: Option<super::LiveSetup>,
    /// Injected stalls of the station loop: (station time, seconds) at which the loop waits,
    /// as on a blocked write (`rpf sim --stall-loop`); empty outside tests of the tick watch.
    pub stalls: Vec<(f64, f64)>,
}

impl Options {
    /// A run of `fleet` as nothing asked otherwise: no recording, no live view, no time
    /// limit, quiet, on the system clock in real time, no fault injected.
    pub fn new(fleet: Fleet) -> Self {
        Self {
            fleet,
            fleet_text: String::new(),
            fleet_origin: String::new(),
            record: None,
            status: StatusMode::Quiet,
            bench: false,
            time_limit: None,
            latency: None,
            speed: 1.0,
            clock: rpf_mocap::Clock::system(),
            simulated: None,
            panic_tasks: Vec::new(),
            live: None,
            stalls: Vec::new(),
        }
    }
}

/// Where poses come from.
pub enum Poses {
    /// Motive or a simulated Motive, through the NatNet client.
    Live(Box<LiveClient>),
    /// The drones' own estimates, from their pose log blocks (`[mocap] source =
    /// "onboard"`): no NatNet client runs, and the wall (or dry-run) clock paces the ticks.
    Onboard,
    /// Recorded frames, played on the recording's own timeline.
    Replay {
        /// The frames, in recorded order.
        frames: VecDeque<PoseFrame>,
        /// The station's clock origin in the recording (UNIX epoch), if it holds one;
        /// otherwise the first frame's receive time is station time 0.
        origin: Option<Duration>,
        /// The recorded ticks, if the recording holds them (a station recording);
        /// otherwise the replay ticks every `1/rate_hz` from the first frame.
        ticks: Vec<rpf_record::RecordedTick>,
        /// Playback speed (1 = as recorded).
        speed: f64,
        /// Station seconds per second of the recording's clock (a sped-up dry run's).
        recorded_speed: f64,
        /// The operator's commands the recorded flight took, at their station times.
        commands: Vec<(f64, rpf_station::OperatorCommand)>,
        /// The drones' link reports the recorded flight took, in order (empty for a
        /// recording without them: the replay's own drones' reports are taken then, and the
        /// pre-flight gates skipped).
        reports: Vec<rpf_record::RecordedReport>,
    },
}
