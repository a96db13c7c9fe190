//! A fleet flown tick by tick in virtual time through the station's pure cores: ideal
//! drones that reach each setpoint by the next tick, a link that answers every mission
//! command at once, and a Motive that sees every drone not occluded.
#![allow(dead_code)] // each test binary uses a different part

use nalgebra::UnitQuaternion;
use rpf_planner::{Method, Vec2};
use rpf_station::{
    Action, DroneStatus, Fleet, Mission, MissionCommand, MissionInput, Phase, Planning, Pose, PoseStore,
    SafetyEvent, SupervisorState, Vec3,
};

/// Six drones swapping places across a 4 m × 4 m netted arena with a lamp stand in the
/// middle and a box, as the repository's `fleet.toml` lays them out.
pub const SIX: &str = r#"
[mocap]
server = "192.168.1.10"

[[radio]]
dongle = 0
channel = 80

[[radio]]
dongle = 1
channel = 76

[arena]
min = [-2.0, -2.0]
max = [2.0, 2.0]
ceiling = 2.5
border_is_obstacle = true
obstacles = [
  { shape = "circle", center = [0.0, 0.0], radius = 0.2 },
  { shape = "rect", center = [0.9, -0.35], size = [0.3, 0.3], yaw_deg = 20.0 },
]

[planner]
method = "orca"
# The ideal drones reach each setpoint by the next tick: lead by one tick only.
lookahead_s = 0.0

[[drone]]
name = "cf1"
uri = "radio://0/80/2M/E7E7E7E701"
start = [1.4, 0.0]
goal = [-1.4, 0.0]

[[drone]]
name = "cf2"
uri = "radio://0/80/2M/E7E7E7E702"
start = [0.7, 1.21]
goal = [-0.7, -1.21]

[[drone]]
name = "cf3"
uri = "radio://0/80/2M/E7E7E7E703"
start = [-0.7, 1.21]
goal = [0.7, -1.21]

[[drone]]
name = "cf4"
uri = "radio://1/76/2M/E7E7E7E704"
start = [-1.4, 0.0]
goal = [1.4, 0.0]

[[drone]]
name = "cf5"
uri = "radio://1/76/2M/E7E7E7E705"
start = [-0.7, -1.21]
goal = [0.7, 1.21]

[[drone]]
name = "cf6"
uri = "radio://1/76/2M/E7E7E7E706"
start = [0.7, -1.21]
goal = [-0.7, 1.21]
"#;

/// The six-drone fleet with `method` ("apf", "orca", "rpf", …).
pub fn six(method: &str) -> Fleet {
    let text = SIX.replace("method = \"orca\"", &format!("method = \"{method}\""));
    Fleet::from_toml(&text, "six.toml").expect("the six-drone fleet is valid")
}

/// `n` drones on a circle of radius `radius` in an arena big enough, each bound for its
/// antipode; no obstacles. Built by hand (a fleet this large exceeds two radios' budget,
/// which the benchmark does not care about).
pub fn ring(n: usize, radius: f64) -> Fleet {
    let mut fleet = six("apf");
    let half = radius + 2.0;
    fleet.arena.min = Vec2::new(-half, -half);
    fleet.arena.max = Vec2::new(half, half);
    fleet.arena.obstacles.clear();
    let template = fleet.drones[0].clone();
    fleet.drones = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let start = Vec2::new(radius * a.cos(), radius * a.sin());
            rpf_station::Drone { name: format!("cf{k}"), start, legs: vec![-start], ..template.clone() }
        })
        .collect();
    fleet
}

/// Height of a Crazyflie's markers standing on the floor, m.
pub const ON_FLOOR: f64 = 0.03;

/// The whole station loop minus the I/O.
pub struct LoopHarness<M> {
    /// The fleet flown.
    pub fleet: Fleet,
    /// The tick under test.
    pub planning: Planning<M>,
    /// Motive's poses, fed every tick.
    pub poses: PoseStore,
    /// One mission per drone.
    pub missions: Vec<Mission>,
    /// Battery voltages the link reports.
    pub batteries: Vec<Option<f64>>,
    /// Where each drone really is.
    pub positions: Vec<Vec3>,
    /// The yaw Motive reports for each drone (`None`: no orientation in the stream), rad.
    pub yaws: Vec<Option<f64>>,
    /// Whether Motive sees each drone.
    pub tracked: Vec<bool>,
    /// Whether each drone's link is up.
    pub linked: Vec<bool>,
    /// Whether ready drones take off (the fleet's go).
    pub go: bool,
    /// Virtual time, s.
    pub now: f64,
    /// Tick period, s.
    pub dt: f64,
    /// Every event of every tick, with its time.
    pub events: Vec<(f64, SafetyEvent)>,
    /// The smallest horizontal distance seen between two drones at flight altitude, m.
    pub min_separation: f64,
}

impl<M: Method> LoopHarness<M> {
    /// Every drone on the floor at its start, missions beginning at t = 0.
    pub fn new(fleet: Fleet, method: M) -> Self {
        let n = fleet.drones.len();
        let planning = Planning::with_method(&fleet, method);
        let missions = fleet.drones.iter().map(|d| Mission::new(d, &fleet.safety, 0.0)).collect();
        let positions = fleet.drones.iter().map(|d| Vec3::new(d.start.x, d.start.y, ON_FLOOR)).collect();
        LoopHarness {
            poses: PoseStore::new(n, &fleet.safety),
            dt: 1.0 / fleet.planner.rate_hz,
            fleet,
            planning,
            missions,
            batteries: vec![Some(4.1); n],
            positions,
            yaws: vec![None; n],
            tracked: vec![true; n],
            linked: vec![true; n],
            go: true,
            now: 0.0,
            events: Vec::new(),
            min_separation: f64::INFINITY,
        }
    }

    /// One tick: Motive, the missions and the link, the planner tick, the ideal drones.
    pub fn step(&mut self) {
        self.before_tick();
        self.tick();
        self.after_tick();
    }

    /// The planner tick alone, at [`LoopHarness::now`].
    pub fn tick(&mut self) {
        self.planning.tick(self.now, &self.poses, &mut self.missions, &self.batteries);
    }

    /// Advances the clock; Motive, the missions and the link.
    pub fn before_tick(&mut self) {
        self.now += self.dt;
        let now = self.now;
        for i in 0..self.positions.len() {
            if self.tracked[i] {
                let orientation = self.yaws[i].map(|y| UnitQuaternion::from_euler_angles(0.0, 0.0, y));
                let pose = Pose { time: now, position: self.positions[i], orientation };
                self.poses.handle_pose(i, pose).expect("a fresh, finite pose");
            }
            let (latest, freshness) = (self.poses.latest(i).copied(), self.poses.freshness(i, now));
            let m = &mut self.missions[i];
            if self.linked[i] {
                // Telemetry: a settled filter on the truth, a ready supervisor.
                let status = DroneStatus {
                    battery_v: self.batteries[i].unwrap_or(4.1),
                    estimate: self.positions[i],
                    position_variance_m2: [1e-5; 3],
                    supervisor: SupervisorState::READY,
                };
                m.handle_status(now, &status);
            }
            m.handle_pose(now, latest.as_ref(), freshness);
            m.handle_timeout(now, freshness, latest.map(|p| p.position.z));
            self.link(i);
            if self.go {
                self.missions[i].take_off(now);
            }
        }
    }

    /// The ideal drones reach their setpoints; the events are kept.
    pub fn after_tick(&mut self) {
        let now = self.now;
        self.events.extend(self.planning.events().iter().map(|e| (now, *e)));
        for (i, action) in self.planning.actions().iter().enumerate() {
            if let (Some(s), true) = (action.setpoint(), self.linked[i]) {
                self.positions[i] = s.position;
            }
        }
        self.measure();
    }

    /// Ticks until `done` holds or `seconds` of virtual time have passed; whether it held.
    pub fn run_until(&mut self, seconds: f64, mut done: impl FnMut(&Self) -> bool) -> bool {
        let end = self.now + seconds;
        while self.now < end {
            self.step();
            if done(self) {
                return true;
            }
        }
        false
    }

    /// Ticks until every drone streams setpoints (flying, or arrived at once).
    pub fn take_off(&mut self) {
        let up = self.run_until(10.0, |f| f.missions.iter().all(Mission::streams_setpoints));
        assert!(up, "not all drones took off: {:?}", self.phases());
    }

    /// Every mission's phase.
    pub fn phases(&self) -> Vec<Phase> {
        self.missions.iter().map(Mission::phase).collect()
    }

    /// This tick's action of drone `i`.
    pub fn action(&self, i: usize) -> Action {
        self.planning.action(i)
    }

    /// The events of the last tick.
    pub fn last_events(&self) -> Vec<SafetyEvent> {
        self.planning.events().to_vec()
    }

    /// The link answers every command at once; the ideal drone climbs and lands at once.
    fn link(&mut self, i: usize) {
        let m = &mut self.missions[i];
        while let Some(command) = m.poll_command() {
            if !self.linked[i] {
                continue;
            }
            match command {
                MissionCommand::Connect => m.handle_input(self.now, MissionInput::Connected),
                MissionCommand::Configure => m.handle_input(self.now, MissionInput::Configured),
                MissionCommand::Arm => m.handle_input(self.now, MissionInput::Armed),
                MissionCommand::Disarm => m.handle_input(self.now, MissionInput::Disarmed),
                MissionCommand::Takeoff { height, .. } => self.positions[i].z = height,
                MissionCommand::Land { .. } => self.positions[i].z = ON_FLOOR,
            }
        }
    }

    fn measure(&mut self) {
        let up: Vec<_> = self.positions.iter().filter(|p| p.z > 0.5).collect();
        for (a, pa) in up.iter().enumerate() {
            for pb in &up[a + 1..] {
                self.min_separation = self.min_separation.min((pa.xy() - pb.xy()).norm());
            }
        }
    }

    /// The horizontal distance of drone `i` to its goal, m.
    pub fn to_goal(&self, i: usize) -> f64 {
        (self.positions[i].xy() - self.missions[i].goal()).norm()
    }
}
