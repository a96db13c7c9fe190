//! The product's planner (`rpf`): the paper's learned field, made safe and complete on
//! fleets and layouts it never trained on.
//!
//! Changes to [`RpfPaper`], each for a failure measured on fleets beyond the
//! paper's (docs/rpf.md, "The product planner"):
//!
//! 0. **Repulsion only, scaled.** The field keeps the repelling half of the inter-robot
//!    force ([`inter_robot_repulsion`]) times [`RpfOptions::inter_robot_scale`]: the
//!    paper's attraction beyond 2λ sums over every robot in range and knots crowds
//!    larger than training's; avoiding contact is the shield's job, so the field's term
//!    only keeps robots comfortably apart. κ = 0.2 was chosen on the `validation` suite
//!    (docs/rpf.md).
//! 1. **Goal relief.** Within [`RpfOptions::goal_relief_m`] of its goal, the robot's
//!    obstacle and inter-robot forces fade as (d_g / relief)², so a goal beside a wall
//!    or beside an arrived robot is a minimum of the field again (the classic fix of
//!    potentials that vanish at the goal). Safety near the goal is the shield's job.
//! 2. **Unsticking.** A robot whose goal distance has not shrunk by
//!    [`RpfOptions::progress_m`] within [`RpfOptions::stall_s`] turns its planned
//!    direction to the right by [`RpfOptions::detour_rad`] for [`RpfOptions::detour_s`]:
//!    robots jammed head-on all turn the same way and circulate past each other, as
//!    drivers keep right. A detour that brings no progress doubles the next one's turn;
//!    beside an obstacle the turn stays small, except near a boxed-in goal
//!    ([`WIDE_NEAR_GOAL_AFTER`]).
//! 3. **Narrow passages** ([`super::passage`]). The paper's nearest-wall repulsion pins a
//!    robot to a corridor's centre line. A robot that meets another head-on in a passage
//!    narrower than [`RpfOptions::passage_m`] leaves the walls to the shield and turns
//!    right; where the two cannot pass side by side, one of them backs out instead, and
//!    there both walls repel, so a robot flies the centre line instead of zigzagging.
//! 4. **The shield** ([`Shield`]) under everything: no contact, whatever the policy's gains.
//! 5. **Guidance** ([`crate::guidance`]): the field pulls towards the next waypoint of the
//!    shortest way through the known map instead of straight at the goal, so a U open
//!    towards the robot or an S between walls is no trap; where the goal is in sight,
//!    nothing changes.
//! 6. **Traffic** ([`super::queue`]): single file one direction at a time, in the order
//!    robots reach the mouths. 7. **Arrival order** ([`super::arrival`]): inner goals first.

use crate::apf::{Forces, attractive, inter_robot_repulsion, repulsive};
use crate::geometry::Vec2;
use crate::guidance::Guidance;
use crate::params::Params;
use crate::shield::{Shield, ShieldError, ShieldOptions};
use crate::situation::Situation;
use crate::wall::soft_wall_following;

use super::arrival::{Arrivals, MAX_YIELD_S};
use super::passage::{Passage, Widths, facing_wall, meeting};
use super::queue::{Queue, Traffic};
use super::rest::{RESTING, heading};
use super::{Command, Info, Method, RpfPaper};

/// The product planner's settings beyond the paper's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RpfOptions {
    /// The safety layer.
    pub shield: ShieldOptions,
    /// Radius around the goal inside which repulsion fades, m.
    pub goal_relief_m: f64,
    /// Least shrink of the goal distance that counts as progress, m.
    pub progress_m: f64,
    /// Time without progress after which a robot detours, s.
    pub stall_s: f64,
    /// How long a detour lasts, s.
    pub detour_s: f64,
    /// How far right a detour turns the planned direction, rad.
    pub detour_rad: f64,
    /// Factor κ on the field's inter-robot repulsion (the repelling half of F_in): the
    /// field only keeps robots comfortably apart, the shield keeps them safe.
    pub inter_robot_scale: f64,
    /// Width below which two facing surfaces make a passage, m: meeting another robot
    /// there, a robot keeps right, or one of the two backs out where they cannot pass side
    /// by side ([`super::passage`]). 0 switches these rules off.
    pub passage_m: f64,
    /// Gap beyond contact (2r) within which a robot ahead counts as met, m.
    pub meeting_m: f64,
    /// Fly the way through the known map ([`crate::guidance`]) rather than straight at the
    /// goal.
    pub guidance: bool,
    /// What a way keeps from every surface beyond r and the shield's obstacle margin, m.
    pub guidance_clearance_m: f64,
    /// One direction at a time through single file ([`super::queue`]): a reservation
    /// queue at each passage's mouths, in the order robots reach them.
    pub traffic: bool,
    /// How much wider than single file a passage is still taken one direction at a time,
    /// m: two robots could just pass there, but slowly and not always.
    pub one_way_m: f64,
    /// Inner goals first where goals are packed ([`super::arrival`]): a robot whose goal
    /// lies on another's way to a goal close by waits short of it until that one is past.
    pub arrival_order: bool,
}

impl Default for RpfOptions {
    fn default() -> Self {
        RpfOptions {
            shield: ShieldOptions::default(),
            goal_relief_m: 1.0,
            progress_m: 0.25,
            stall_s: 4.0,
            detour_s: 2.0,
            detour_rad: 0.2,
            inter_robot_scale: 0.2,
            passage_m: 0.8,
            meeting_m: 0.15,
            guidance: true,
            guidance_clearance_m: 0.06,
            traffic: true,
            one_way_m: 0.05,
            arrival_order: true,
        }
    }
}

impl RpfOptions {
    /// The same settings for a planner that ticks every `step_s`.
    pub fn with_step(self, step_s: f64) -> Self {
        RpfOptions { shield: self.shield.with_step(step_s), ..self }
    }
}

/// Within this of an obstacle surface a detour turns at most twice its first turn, m.
pub const WALL_NEAR_M: f64 = 1.0;

/// Failed detours after which a robot within [`RpfOptions::goal_relief_m`] of its goal
/// turns as wide beside an obstacle as in the open: its goal is boxed in (an obstacle on
/// one side, an arrived robot, which never moves, on the other) and only the long way
/// round reaches it. Far from the goal a stall beside an obstacle is a queue at a door,
/// where wide turns run robots along the wall, away from the gap.
pub const WIDE_NEAR_GOAL_AFTER: u32 = 3;

/// Failed detours after which a robot at rest in the open turns wider than a right angle: a
/// robot wedged between two arrived robots (which never move) whose gap is too narrow for it
/// has its goal beyond the gap, and the shield stops every turn of up to 90° from its way
/// (`grid-36-s0.6`, seed 18: held for 85 s); only backing out frees it.
pub const WEDGED_AFTER: u32 = 4;

/// The turn of a wedged robot's detours, rad: back and to the right.
const WEDGED_TURN_RAD: f64 = 3.0 * std::f64::consts::FRAC_PI_4;

/// How much further than contact with the shield's margin a way must pass an arrived
/// robot not to be in its way, m ([`super::arrival`]).
const ARRIVAL_GAP_M: f64 = 0.06;

/// Within this of its waiting spot a robot holds still, m.
const SETTLED_M: f64 = 0.05;

/// One robot's progress towards its goal.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Progress {
    /// The least goal distance since the last progress, m.
    best_m: f64,
    /// Ticks since then.
    stalled: u32,
    /// Ticks of detour left.
    detour: u32,
    /// Detours since the last progress.
    failed: u32,
    /// The turn of the current detour, rad.
    turn_rad: f64,
}

impl Progress {
    const NEW: Progress = Progress { best_m: f64::INFINITY, stalled: 0, detour: 0, failed: 0, turn_rad: 0.0 };
}

/// The product planner: [`RpfPaper`]'s gains, goal relief, unsticking, and the shield.
#[derive(Clone, Debug)]
pub struct Rpf {
    paper: RpfPaper,
    shield: Shield,
    options: RpfOptions,
    stall_ticks: u32,
    detour_ticks: u32,
    progress: Vec<Progress>,
    guidance: Guidance,
    queue: Queue,
    arrivals: Arrivals,
    yield_ticks: u32,
}

/// Whole ticks in `s` seconds of `step_s` each, at least one and at most a day's worth.
fn ticks(s: f64, step_s: f64) -> u32 {
    let n = (s / step_s).round();
    if n.is_finite() { n.clamp(1.0, 864_000.0) as u32 } else { 1 }
}

impl Rpf {
    /// The product planner on top of the paper's `paper` (its policy and sampling).
    pub fn new(paper: RpfPaper, options: RpfOptions) -> Result<Self, ShieldError> {
        let check = |what, value: f64, lo: f64, hi: f64, range| {
            if value.is_finite() && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(ShieldError { what, range, value })
            }
        };
        check("goal_relief_m", options.goal_relief_m, 0.0, 100.0, "in [0, 100] m")?;
        check("progress_m", options.progress_m, 0.0, 100.0, "in [0, 100] m")?;
        check("stall_s", options.stall_s, 0.0, 3600.0, "in [0, 3600] s")?;
        check("detour_s", options.detour_s, 0.0, 3600.0, "in [0, 3600] s")?;
        check("detour_rad", options.detour_rad, 0.0, std::f64::consts::PI, "in [0, π] rad")?;
        check("passage_m", options.passage_m, 0.0, 10.0, "in [0, 10] m")?;
        check("meeting_m", options.meeting_m, 0.0, 10.0, "in [0, 10] m")?;
        check("guidance_clearance_m", options.guidance_clearance_m, 0.0, 10.0, "in [0, 10] m")?;
        check("one_way_m", options.one_way_m, 0.0, 10.0, "in [0, 10] m")?;
        let shield = Shield::new(options.shield)?;
        let step = options.shield.step_s;
        Ok(Rpf {
            paper,
            shield,
            stall_ticks: ticks(options.stall_s, step),
            detour_ticks: ticks(options.detour_s, step),
            options,
            progress: Vec::new(),
            guidance: Guidance::default(),
            queue: Queue::default(),
            arrivals: Arrivals::default(),
            yield_ticks: ticks(MAX_YIELD_S, step),
        })
    }

    /// Its settings.
    pub fn options(&self) -> RpfOptions {
        self.options
    }

    /// The paper's method underneath.
    pub fn paper(&self) -> &RpfPaper {
        &self.paper
    }

    /// Every robot's way through the known map (empty with guidance off).
    pub fn guidance(&self) -> &Guidance {
        &self.guidance
    }

    /// The point robot `robot` of `s` flies to this tick: its way's waypoint in sight, or
    /// the goal with guidance off; and how far it still has to fly along its way.
    fn guide(&mut self, params: &Params, s: &Situation<'_>, clearance_m: f64) -> (Vec2, f64) {
        if !self.options.guidance {
            return (s.goal, s.goal_distance());
        }
        let margin =
            params.safety_radius + self.options.shield.obstacle_margin_m + self.options.guidance_clearance_m;
        let target = self.guidance.target(s.robot, s.obstacles, s.me.position, s.goal, clearance_m, margin);
        (target, self.guidance.remaining(s.robot, &s.me.position, &s.goal))
    }

    /// Updates robot `robot`'s progress; how far right it turns this tick, if it detours.
    /// Each detour that does not bring progress doubles the next one's turn, up to 90° in
    /// the open (135° for a robot held still there: [`WEDGED_AFTER`]) and twice the first
    /// turn within [`WALL_NEAR_M`] of an obstacle (unless the goal is boxed in:
    /// [`WIDE_NEAR_GOAL_AFTER`]): a small turn frees most jams, an exactly symmetric ring
    /// of robots needs a wide one. `at_rest`: the robot is not moving.
    fn detour(&mut self, robot: usize, goal_m: f64, near_wall: bool, at_rest: bool) -> Option<f64> {
        self.reserve(robot + 1);
        let p = &mut self.progress[robot];
        if goal_m < p.best_m - self.options.progress_m || !p.best_m.is_finite() {
            p.best_m = goal_m;
            p.stalled = 0;
            p.failed = 0;
        } else {
            p.stalled = p.stalled.saturating_add(1);
        }
        if p.stalled >= self.stall_ticks {
            p.detour = self.detour_ticks;
            p.stalled = 0;
            p.best_m = goal_m;
            let doubled = self.options.detour_rad * f64::from(1u32 << p.failed.min(4));
            // In the open a stubborn jam gets up to a right angle; beside a wall a wide turn
            // only runs the robot along it, away from the gap it must use, unless the goal
            // is right there and small turns have failed.
            let boxed_in = goal_m < self.options.goal_relief_m && p.failed >= WIDE_NEAR_GOAL_AFTER;
            let capped = near_wall && !boxed_in;
            let wedged = at_rest && p.failed >= WEDGED_AFTER;
            let open = if wedged { WEDGED_TURN_RAD } else { std::f64::consts::FRAC_PI_2 };
            let most = if capped { 2.0 * self.options.detour_rad } else { open };
            p.turn_rad = doubled.min(most.max(self.options.detour_rad));
            p.failed = p.failed.saturating_add(1);
        }
        if p.detour > 0 {
            p.detour -= 1;
            Some(p.turn_rad)
        } else {
            None
        }
    }

    /// What the queue at passages and the arrival order make of `planned` for the robot
    /// of `s`: the centre line of a lane it is granted, or a hold (true: waiting, which is
    /// not a stall) at its waiting spot or short of its goal.
    fn queued(
        &mut self,
        params: &Params,
        s: &Situation<'_>,
        traffic: Traffic,
        giving_way: bool,
        planned: &mut Vec2,
    ) -> bool {
        // Every tick, so that the rule knows who is still flying.
        let o = &self.options;
        let block_m = 2.0 * params.safety_radius + o.shield.robot_margin_m + ARRIVAL_GAP_M;
        let yielding = self.arrivals.yielding(s.robot, s.me.position, s.goal, block_m, self.yield_ticks);
        let hold = match traffic {
            // The robot flies to its spot and holds there until the lane is its way's.
            Traffic::Wait { spot } => {
                let to = spot - s.me.position;
                Some(if to.norm() < SETTLED_M {
                    Vec2::zeros()
                } else {
                    to * (params.speed / to.norm()).min(1.0)
                })
            }
            // Giving way inside wins: the other has the lane.
            Traffic::Enter { toward } if !giving_way => {
                let to = toward - s.me.position;
                if to.norm() > 1e-6 {
                    *planned = to * (params.speed / to.norm());
                }
                None
            }
            Traffic::Enter { .. } => None,
            Traffic::Go if !giving_way && o.arrival_order && yielding => Some(Vec2::zeros()),
            Traffic::Go => None,
        };
        if let Some(v) = hold {
            *planned = v;
        }
        hold.is_some()
    }
}

impl Method for Rpf {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        let nearest = s.obstacles.nearest(&s.me.position);
        let (eta, lambda) = self.paper.gains(params, s, nearest.as_ref());
        // The paper's forces, with the inter-robot term's repelling half only (one pass over
        // the neighbours, not the paper's sum computed and replaced).
        let clearance_m = nearest.as_ref().map_or(f64::INFINITY, |n| n.distance);
        let (target, way_m) = self.guide(params, s, clearance_m);
        // The rules for passages look ahead along the way, not across walls to the goal.
        let guided = Situation { goal: target, ..*s };
        let mut forces = Forces {
            attractive: attractive(&s.me.position, &target),
            repulsive: nearest
                .as_ref()
                .map_or_else(Vec2::zeros, |n| repulsive(n, eta, params.influence_range)),
            inter_robot: inter_robot_repulsion(&s.me.position, s.others, lambda, params.detection_range)
                * self.options.inter_robot_scale,
        };
        // Progress and goal relief go by the way still to fly: behind a wall, a goal a
        // metre away is still far.
        let goal_m = way_m;
        let near_wall = nearest.as_ref().is_some_and(|n| n.distance < WALL_NEAR_M);
        let failed = self.progress.get(s.robot).map_or(0, |p| p.failed);
        let at_rest = s.me.velocity.norm() < RESTING * params.speed;
        let mut turn = self.detour(s.robot, goal_m, near_wall, at_rest);
        if self.options.guidance
            && self.progress[s.robot].failed != failed
            && self.progress[s.robot].failed > 0
        {
            // Stalled: search the way again from here.
            let margin = params.safety_radius
                + self.options.shield.obstacle_margin_m
                + self.options.guidance_clearance_m;
            self.guidance.stalled(s.robot, s.obstacles, s.me.position, s.goal, margin);
        }
        let o = &self.options;
        let r = params.safety_radius;
        let widths = Widths {
            passage_m: o.passage_m,
            single_file_m: 2.0 * (r + o.shield.obstacle_margin_m) + 2.0 * r + o.shield.robot_margin_m,
            meeting_m: o.meeting_m,
        };
        if let Some(wall) = facing_wall(&guided, nearest.as_ref(), widths) {
            forces.repulsive += repulsive(&wall, eta, params.influence_range);
        }
        let rule = meeting(params, &guided, nearest.as_ref(), widths);
        match rule {
            Passage::Free => {}
            Passage::KeepRight => {
                forces.repulsive = Vec2::zeros();
                turn = Some(turn.map_or(o.detour_rad, |t| t.max(o.detour_rad)));
            }
            // The field stays whole, so walls and the arena's border still turn the robot as it
            // backs out; only its pull changes, from the goal to away from the other.
            Passage::GiveWay { pull } => {
                forces.attractive = pull;
                turn = None;
            }
        }
        let giving_way = matches!(rule, Passage::GiveWay { .. });
        let pull = target - s.me.position;
        // Every tick, whatever the rules for meetings say, so that the queue knows where
        // everyone is.
        let traffic = if o.traffic && pull.norm() > 0.0 {
            let one_way = Widths { single_file_m: widths.single_file_m + o.one_way_m, ..widths };
            let keep_m = r + o.shield.obstacle_margin_m + o.guidance_clearance_m;
            self.queue.decide(&guided, nearest.as_ref(), pull / pull.norm(), one_way, keep_m)
        } else {
            Traffic::Go
        };
        if goal_m < self.options.goal_relief_m && !giving_way {
            let k = (goal_m / self.options.goal_relief_m).powi(2);
            forces.repulsive *= k;
            forces.inter_robot *= k;
        }
        let heading = heading(params, s, &target);
        let steer = soft_wall_following(&forces, &heading, params.wall_threshold);
        let mut info = Info { gains: Some((eta, lambda)), area: Some(steer.area), ..Info::default() };
        let mut planned = Command::along(params, &s.me, &steer.force, info).velocity;
        if let Some(turn) = turn {
            let (sin, cos) = (-turn).sin_cos();
            planned = Vec2::new(cos * planned.x - sin * planned.y, sin * planned.x + cos * planned.y);
            info.detour = true;
        }
        info.detour |= giving_way;
        if self.queued(params, s, traffic, giving_way, &mut planned) {
            if let Some(p) = self.progress.get_mut(s.robot) {
                p.stalled = 0;
                p.detour = 0;
            }
            info.detour = true;
        }
        let velocity = self.shield.filter(params, s, planned);
        info.shielded = self.shield.acted();
        Command::flying(&s.me, velocity, info)
    }

    fn reserve(&mut self, robots: usize) {
        self.paper.reserve(robots);
        self.guidance.reserve(robots);
        self.queue.reserve(robots);
        self.arrivals.reserve(robots);
        if self.progress.len() < robots {
            self.progress.resize(robots, Progress::NEW);
        }
    }

    fn way(&self, robot: usize) -> &[Vec2] {
        self.guidance.way(robot)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::policy::{FastPolicy, PolicyKind, PolicyWeights};
    use crate::situation::RobotState;

    fn rpf() -> Rpf {
        let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 5)));
        Rpf::new(RpfPaper::new(policy).unwrap(), RpfOptions::default()).unwrap()
    }

    #[test]
    fn settings_out_of_range_are_refused_by_name() {
        let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 5)));
        let paper = RpfPaper::new(policy).unwrap();
        let bad = RpfOptions { detour_rad: 4.0, ..RpfOptions::default() };
        let e = Rpf::new(paper.clone(), bad).unwrap_err();
        assert_eq!(e.to_string(), "safety layer: detour_rad must be in [0, π] rad, is 4");
        assert!(Rpf::new(paper.clone(), RpfOptions { stall_s: f64::NAN, ..RpfOptions::default() }).is_err());
        assert!(Rpf::new(paper, RpfOptions::default().with_step(0.0)).is_err());
        assert_eq!(ticks(4.0, 0.1), 40);
        assert_eq!(ticks(f64::INFINITY, 0.1), 1);
    }

    /// A goal 0.2 m from a wall: the paper's repulsion there (η up to 0.1 at d_o ≈ 0.3 m) is
    /// several times the unit attraction; faded by (d_g / 1 m)², the goal pulls again.
    #[test]
    fn goal_relief_lets_a_robot_reach_a_goal_beside_a_wall() {
        let params = Params::default();
        let wall =
            Obstacles::new(vec![Obstacle::Border { min: Vec2::new(-3.0, -3.0), max: Vec2::new(3.0, 3.0) }]);
        let goal = Vec2::new(2.8, 0.0);
        let me = RobotState::facing(Vec2::new(2.5, 0.0), goal);
        let s = Situation { robot: 0, me, goal, obstacles: &wall, others: &[] };
        let c = rpf().plan(&params, &s);
        assert!(c.velocity.normalize().dot(&Vec2::x()) > 0.9, "{c:?}");
    }

    #[test]
    fn a_robot_without_progress_detours_to_the_right_for_a_while() {
        let params = Params::default();
        let none = Obstacles::none();
        let me = RobotState::facing(Vec2::zeros(), Vec2::new(5.0, 0.0));
        let s = Situation { robot: 3, me, goal: Vec2::new(5.0, 0.0), obstacles: &none, others: &[] };
        let mut rpf = rpf();
        // The robot never moves: the first tick sets the mark, 40 more (4 s) start a detour.
        let detours: Vec<bool> = (0..70).map(|_| rpf.plan(&params, &s).info.detour).collect();
        assert!(!detours[..40].iter().any(|d| *d), "{detours:?}");
        assert!(detours[40..60].iter().all(|d| *d), "a 2 s detour: {detours:?}");
        assert!(!detours[60], "{detours:?}");
        // To the right: the heading turns clockwise from the goal's direction; a detour
        // that brought no progress doubles the next one's turn (4 s after the first began).
        let mut fresh = self::rpf();
        let planned: Vec<Command> = (0..81).map(|_| fresh.plan(&params, &s)).collect();
        let (first, second) = (planned[40], planned[80]);
        assert!(first.info.detour && second.info.detour, "{first:?} {second:?}");
        let turn = |c: &Command| -c.velocity.y.atan2(c.velocity.x);
        assert!(turn(&first) > 0.0 && turn(&second) > 1.5 * turn(&first), "{first:?} {second:?}");
    }

    /// The turns of the first `n` detours of a robot that never moves, `goal_m` from its
    /// goal, beside an obstacle or not.
    fn turns(goal_m: f64, near_wall: bool, at_rest: bool, n: usize) -> Vec<f64> {
        let mut rpf = rpf();
        let mut turns = Vec::new();
        let mut before = None;
        while turns.len() < n {
            let now = rpf.detour(0, goal_m, near_wall, at_rest);
            if let (Some(t), None) = (now, before) {
                turns.push(t);
            }
            before = now;
        }
        turns
    }

    #[test]
    fn beside_an_obstacle_detours_stay_small_unless_the_goal_is_boxed_in() {
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        let half_pi = std::f64::consts::FRAC_PI_2;
        // In the open: 0.2, doubling, up to a right angle.
        assert!(close(&turns(3.0, false, false, 5), &[0.2, 0.4, 0.8, half_pi, half_pi]));
        // Beside a wall, far from the goal (a queue at a door): never beyond 0.4 rad.
        assert!(close(&turns(3.0, true, false, 5), &[0.2, 0.4, 0.4, 0.4, 0.4]));
        // Beside a wall within 1 m of the goal: small turns first, then, after three
        // failed detours, as wide as in the open.
        assert!(
            close(&turns(0.6, true, false, 5), &[0.2, 0.4, 0.4, half_pi, half_pi]),
            "{:?}",
            turns(0.6, true, false, 5)
        );
        // Held still in the open (wedged between arrived robots): after four failed
        // detours, back and to the right; moving, never beyond a right angle.
        let back = 3.0 * std::f64::consts::FRAC_PI_4;
        assert!(close(&turns(3.0, false, true, 6), &[0.2, 0.4, 0.8, half_pi, back, back]));
        assert!(close(&turns(3.0, true, true, 5), &[0.2, 0.4, 0.4, 0.4, 0.4]), "beside a wall, small");
    }
}
