//! The second layer of `fleet.toml`: the validated fleet, every default filled in, in SI
//! units and the planner's types. [`crate::check_str`] builds one only when every check
//! passes; the fields are public so tests and simulations can build fleets of their own.

use std::net::{IpAddr, Ipv4Addr};

use rpf_planner::{MethodName, Obstacle, Obstacles, Params, PolicySource, Vec2};

pub use crate::schema::{PositionSource, RigidBody, Transmission, UpAxis};
use crate::uri::{Datarate, DroneUri};

/// The defaults of keys a fleet file may leave out, in one place (docs/fleet.md lists them
/// with the keys).
pub mod defaults {
    /// NatNet's command port (natnet.md §1).
    pub const COMMAND_PORT: u16 = 1510;
    /// NatNet's data port.
    pub const DATA_PORT: u16 = 1511;
    /// NatNet's default multicast group.
    pub const MULTICAST_GROUP: [u8; 4] = [239, 255, 42, 99];
    /// Motive's default capture rate, Hz.
    pub const MOCAP_RATE_HZ: f64 = 120.0;
    /// The pose log block's default rate with `source = "onboard"`, Hz: five samples within
    /// the default `pose_stale_s`, so one lost log packet is no stale pose.
    pub const ONBOARD_RATE_HZ: f64 = 50.0;
    /// The pose log block's fastest rate, Hz: the log subsystem's period is counted in
    /// 10 ms.
    pub const ONBOARD_RATE_MAX_HZ: f64 = 100.0;
    /// Packets a Crazyradio sends per second before USB becomes the bottleneck: the dongle is
    /// serviced in 1 ms USB intervals (Bitcraze, 2016, "Crazyswarm"; crtp.md §12).
    pub const RADIO_BUDGET: f64 = 1000.0;
    /// The policy a method flies when `[planner]` names none: the shipped one of the kind
    /// it needs (`MethodName::policy_kind`: `ppo.onnx` for `ppo`, `rpf.onnx` for `rpf` and
    /// `rpf-paper`), built into the binary so that a fleet file flies from any folder. A
    /// method without a policy (`apf`, `orca`) never loads the source it carries.
    pub const fn policy(method: rpf_planner::MethodName) -> rpf_planner::Shipped {
        match method.policy_kind() {
            Some(kind) => rpf_planner::Shipped::of_kind(kind),
            None => rpf_planner::Shipped::Rpf,
        }
    }
    /// The planner's tick rate, Hz (the paper's dt = 0.1 s).
    pub const PLANNER_RATE_HZ: f64 = 10.0;
    /// How far ahead of the drone a setpoint leads, s of travel at v: the Crazyflie's
    /// position controller closes about 1/0.5 s of the error per second (`posCtlPid` xKp
    /// = 2), so a setpoint v · 0.5 s ahead makes it fly at about v.
    pub const LOOKAHEAD_S: f64 = 0.5;
    /// Vanilla APF's fixed gains, as the paper compares it (η, λ).
    pub const APF_GAINS: (f64, f64) = (0.05, 2.0);
    /// How RPF reads its gains: drawn from the policy, correlated over this time, s.
    pub const CORRELATION_S: f64 = rpf_planner::Correlated::DEFAULT_CORRELATION_S;
    /// Altitude the drones fly at, m.
    pub const FLIGHT_ALTITUDE: f64 = 1.0;
    /// A pose older than this is stale: the drone holds, s (12 frames at 120 Hz).
    pub const POSE_STALE_S: f64 = 0.1;
    /// A pose older than this is lost: the drone lands in place, s.
    pub const POSE_LOST_S: f64 = 1.0;
    /// No ack for this long and the link is lost, s: the firmware's own watchdog levels the
    /// drone out at 0.5 s without setpoints (crtp.md §2.5), so we know by then.
    pub const LINK_LOST_S: f64 = 0.5;
    /// Battery warning, V (Crazyswarm2's `voltage_warning`).
    pub const BATTERY_WARN_V: f64 = 3.8;
    /// Battery critical: the drone lands, V (Crazyswarm2's `voltage_critical`).
    pub const BATTERY_CRITICAL_V: f64 = 3.7;
    /// The geofence lies this far inside the arena's bounds, m.
    pub const GEOFENCE_MARGIN: f64 = 0.2;
    /// How far a Crazyflie may stray from where its setpoints put it in one tick, m: its
    /// position controller lags a moving setpoint by a few centimetres at 0.5 m/s.
    pub const TRACKING_MARGIN: f64 = 0.05;
    /// Lowest battery at rest to take off with, V: a cell resting below sags under hover
    /// load (about 0.25 V) under `BATTERY_CRITICAL_V` within seconds of take-off.
    pub const BATTERY_TAKEOFF_V: f64 = 3.95;
    /// How far the drone's own estimate may lie from Motive's pose before arming, m: a
    /// converged filter fed its own body's poses sits within a centimetre or two.
    pub const ESTIMATE_TOLERANCE: f64 = 0.1;
    /// Every Kalman position variance must stay below this before arming, m²: cflib's
    /// `reset_estimator` threshold (a standard deviation of about 3 cm).
    pub const KALMAN_VARIANCE_M2: f64 = 1e-3;
    /// Connecting and reading the parameter table, s.
    pub const CONNECT_TIMEOUT_S: f64 = 10.0;
    /// From the takeoff command to being at the takeoff height, s.
    pub const TAKEOFF_TIMEOUT_S: f64 = 5.0;
    /// From the land command to being on the floor, s.
    pub const LAND_TIMEOUT_S: f64 = 10.0;
    /// `[safety] stall_after_s`, s: a flying drone that has come no closer to its goal for
    /// this long lands where it is (docs/failsafes.md, "No progress").
    pub const STALL_AFTER_S: f64 = 20.0;
    /// How far from its start a drone may sit before takeoff, m.
    pub const START_TOLERANCE: f64 = 0.1;
    /// The drone's state log block, Hz (Crazyswarm2's pose log default).
    pub const LOG_RATE_HZ: f64 = 10.0;
    /// The battery and supervisor log block, Hz (Crazyswarm2's status default).
    pub const STATUS_RATE_HZ: f64 = 1.0;
}

/// A fleet: where poses come from, the radios, the arena, the planner, the safety limits and
/// the drones.
#[derive(Clone, Debug, PartialEq)]
pub struct Fleet {
    /// The Motive connection.
    pub mocap: Mocap,
    /// The Crazyradios, in file order.
    pub radios: Vec<Radio>,
    /// The flight volume and its obstacles.
    pub arena: Arena,
    /// The planner every drone runs.
    pub planner: Planner,
    /// Failsafe thresholds.
    pub safety: Safety,
    /// Who may connect to the live view besides its built-in allow-list (`[live]`).
    pub live: LiveAccess,
    /// Every drone, enabled or not, in file order.
    pub drones: Vec<Drone>,
}

impl Fleet {
    /// The drones that fly.
    pub fn enabled(&self) -> impl Iterator<Item = &Drone> {
        self.drones.iter().filter(|d| d.enabled)
    }

    /// The enabled drones on radio `radio` (an index into [`Fleet::radios`]).
    pub fn on_radio(&self, radio: usize) -> impl Iterator<Item = &Drone> {
        self.enabled().filter(move |d| d.radio == Some(radio))
    }
}

/// `[mocap]`: where positions come from, and how to reach Motive.
#[derive(Clone, Debug, PartialEq)]
pub struct Mocap {
    /// Motive's NatNet stream, or each drone's own estimate. With
    /// [`PositionSource::Onboard`] the NatNet fields below are unused.
    pub source: PositionSource,
    /// The Motive PC.
    pub server: IpAddr,
    /// The station's interface on the mocap network (0.0.0.0: let the OS pick).
    pub local_interface: IpAddr,
    /// Multicast or unicast, as set in Motive.
    pub transmission: Transmission,
    /// The multicast group Motive sends to.
    pub multicast_group: Ipv4Addr,
    /// NatNet command port.
    pub command_port: u16,
    /// NatNet data port.
    pub data_port: u16,
    /// Motive's streamed up axis.
    pub up_axis: UpAxis,
    /// The frame rate Motive is expected to stream at, Hz; with `source = "onboard"`, the
    /// rate of each drone's pose log block.
    pub rate_hz: f64,
}

impl Mocap {
    /// The drones position themselves: poses come from their pose log blocks, none is
    /// forwarded, and no NatNet client runs.
    pub fn onboard(&self) -> bool {
        self.source == PositionSource::Onboard
    }

    /// The frame rate of a Motive streaming for this fleet (a simulated one: the dry run,
    /// `rpf sim --serve`): `rate_hz`, or Motive's default when `rate_hz` is the pose log's.
    pub fn motive_rate_hz(&self) -> f64 {
        if self.onboard() { defaults::MOCAP_RATE_HZ } else { self.rate_hz }
    }
}

/// `[[radio]]`: one Crazyradio and what it sends.
#[derive(Clone, Debug, PartialEq)]
pub struct Radio {
    /// USB index, as in the URIs' `radio://<dongle>/…`.
    pub dongle: u8,
    /// The one channel this dongle stays on.
    pub channel: u8,
    /// Air data rate.
    pub datarate: Datarate,
    /// Send external poses as packed broadcasts (several drones per packet, no ack) rather
    /// than one unicast packet per drone.
    pub pose_broadcast: bool,
    /// Send orientation too (packed poses: 2 drones per packet) or position only (4 per
    /// packet; the estimator takes yaw from its gyro).
    pub pose_orientation: bool,
    /// External poses per drone per second.
    pub pose_rate_hz: f64,
    /// Packets per second this radio may send ([`crate::budget`]).
    pub budget: f64,
}

/// `[arena]`: the flight volume (its box is the geofence) and the static obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct Arena {
    /// Lower-left corner, m.
    pub min: Vec2,
    /// Upper-right corner, m.
    pub max: Vec2,
    /// Highest allowed altitude, m.
    pub ceiling: f64,
    /// Default altitude of flight (each drone's takeoff height), m.
    pub flight_altitude: f64,
    /// Whether the planner treats the border as an obstacle (a netted arena: yes).
    pub border_is_obstacle: bool,
    /// The obstacles, in the planner's shapes.
    pub obstacles: Vec<Obstacle>,
}

impl Arena {
    /// The obstacles the planner avoids: the listed ones, and the border if it repels.
    pub fn planner_obstacles(&self) -> Obstacles {
        self.obstacles_with_border_in(0.0)
    }

    /// The listed obstacles, and the border moved `inset_m` in on every side if it repels
    /// (the station's planner sees it at the geofence: `rpf_station::SafetyFilter::planner_obstacles`).
    pub fn obstacles_with_border_in(&self, inset_m: f64) -> Obstacles {
        let mut items = self.obstacles.clone();
        if self.border_is_obstacle {
            let shift = Vec2::new(inset_m, inset_m);
            items.push(Obstacle::Border { min: self.min + shift, max: self.max - shift });
        }
        Obstacles::new(items)
    }
}

/// `[planner]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Planner {
    /// Which planner.
    pub method: MethodName,
    /// The policy (for `rpf`, `rpf-paper` and `ppo`): the shipped one unless the file names
    /// one; a relative file is resolved against the fleet file's directory by
    /// [`crate::check_file`].
    pub policy: PolicySource,
    /// Ticks per second.
    pub rate_hz: f64,
    /// A setpoint leads the drone by its planned velocity times this, s (at least one
    /// tick): the drone's position controller turns the lead into speed.
    pub lookahead_s: f64,
    /// Speed, safety radius r, detection range d_r, influence range ρ and the rest.
    pub params: Params,
    /// Vanilla APF's fixed gains (η, λ), used when `method = "apf"`.
    pub apf_gains: (f64, f64),
    /// How `method = "rpf"` reads its gains from the policy.
    pub gains: Gains,
    /// How drones go from one leg to the next.
    pub legs: LegMode,
}

/// `[planner] legs`: how drones with several legs go from one to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LegMode {
    /// Every flying drone waits at its leg's goal (and its hold) until all have arrived,
    /// then all go on at once: a synchronised swap, a formation change.
    #[default]
    Together,
    /// Each drone goes on once it has arrived and held.
    Independent,
}

impl Drone {
    /// Where it flies to first, m: its one `goal`, or the first of its `goals`.
    pub fn goal(&self) -> Vec2 {
        self.legs.first().copied().unwrap_or(self.start)
    }

    /// How many legs it flies in all (`legs × repeat`).
    pub fn leg_count(&self) -> usize {
        self.legs.len().saturating_mul(usize::try_from(self.repeat).unwrap_or(usize::MAX))
    }
}

/// `[planner] gains`: how RPF reads its gains from the policy (docs/rpf.md, "Sampled
/// gains"); the planner owns the type, so the fleet file and `rpf eval` mean the same.
pub use rpf_planner::Gains;

/// `[safety]`: the thresholds of docs/failsafes.md.
#[derive(Clone, Debug, PartialEq)]
pub struct Safety {
    /// Pose age above which a drone holds, s.
    pub pose_stale_s: f64,
    /// Pose age above which a drone lands in place, s.
    pub pose_lost_s: f64,
    /// Time without an ack after which a link is lost, s.
    pub link_lost_s: f64,
    /// Battery voltage that raises a warning, V.
    pub battery_warn_v: f64,
    /// Battery voltage that lands the drone, V.
    pub battery_critical_v: f64,
    /// Distance inside the arena's bounds where the geofence lies, m.
    pub geofence_margin: f64,
    /// Distance between two drones below which both hold, m (default 2r).
    pub min_separation: f64,
    /// Added to `min_separation` for the distance the next setpoints may leave between two
    /// drones: closer, and closing, both stop where they are, m.
    pub tracking_margin: f64,
    /// Lowest battery at rest to arm and take off with, V (a pre-flight gate).
    pub battery_takeoff_v: f64,
    /// Largest distance between the drone's estimate and Motive's pose to arm, m.
    pub estimate_tolerance: f64,
    /// Every Kalman position variance must stay below this to arm, m².
    pub kalman_variance_m2: f64,
    /// Bound on connecting, reading parameters and the pre-flight gates, s.
    pub connect_timeout_s: f64,
    /// Bound on reaching the takeoff height, s.
    pub takeoff_timeout_s: f64,
    /// Bound on landing, s.
    pub land_timeout_s: f64,
    /// How long a flying drone may come no closer to its goal before it lands where it is, s.
    pub stall_after_s: f64,
}

/// `[live]`: the origins and host names the live view accepts on top of its own list
/// (docs/live.md, "Who may connect"); rpf-live does the matching.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LiveAccess {
    /// Browser origins (`https://foxglove.example.org`), lowercase, without a trailing `/`.
    pub allowed_origins: Vec<String>,
    /// Host names the view may be reached by (`lab-pc.local`), lowercase, without a port.
    pub allowed_hosts: Vec<String>,
}

/// `[[drone]]`, with `[defaults]` applied.
#[derive(Clone, Debug, PartialEq)]
pub struct Drone {
    /// Its name in logs, status and recordings.
    pub name: String,
    /// How the station reaches it: a Crazyradio, or UDP (CrazySim, `rpf sim --serve`).
    pub uri: DroneUri,
    /// Its Motive rigid body (by default the drone's name).
    pub rigid_body: RigidBody,
    /// Where it stands before takeoff, m.
    pub start: Vec2,
    /// How far from `start` Motive may see it and takeoff still be allowed, m.
    pub start_tolerance: f64,
    /// The goals of its legs in order (`goals`, or just `goal`), m; never empty.
    pub legs: Vec<Vec2>,
    /// How long it holds at each leg's goal before the next, s.
    pub hold_s: f64,
    /// How many times it flies the list of legs (at least 1).
    pub repeat: u32,
    /// The altitude it takes off to and flies at, m.
    pub takeoff_height: f64,
    /// Whether it flies (`enabled = false` keeps a spare in the file).
    pub enabled: bool,
    /// Rate of its state log block, Hz.
    pub log_rate_hz: f64,
    /// Rate of its battery/supervisor log block, Hz.
    pub status_rate_hz: f64,
    /// Index into [`Fleet::radios`] of the radio its URI names; `None` for a drone over UDP,
    /// and for a disabled drone whose radio is not in the file (an enabled drone with a
    /// radio URI always has one).
    pub radio: Option<usize>,
}
