//! The reservation queue at single-file passages (docs/rpf.md, "Traffic"): one direction
//! at a time, in the order robots reach the mouth, decided where every robot is seen.
//!
//! A passage too narrow to pass another in (a door or a corridor, found from the map by
//! [`super::traffic`]) is a [`Lane`]: its centre line between its two mouths. A robot whose
//! pull leads into a lane, or that is inside one, holds a [`Claim`] on it: the direction it
//! goes, whether it is inside, and when it first reached the mouth. The planner of the
//! whole fleet keeps every robot's claim, so each robot's decision sees all of them, not
//! only the neighbours within its detection range: the station is centralised, and the
//! queue is its decision.
//!
//! The rules, each with a test below:
//!
//! 1. **Order kept.** A robot at a mouth may enter unless a robot going the other way is
//!    inside, or reached its own mouth earlier (ties by robot index). Robots going the same
//!    way never hold each other up: they follow in single file.
//! 2. **The direction switches when the lane empties**: the earliest robot waiting the other
//!    way is held only by those inside, and once they are out it goes.
//! 3. **No starvation**: a robot that reaches the mouth behind a stream waits for every
//!    robot waiting the other way that came before it, so a continuous stream is cut at
//!    the first robot that arrives after one on the other side.
//! 4. **Waiting spots clear of the exit path**: a robot held waits at a spot of its own
//!    beside the mouth, off the lane's axis, rank by rank, so those leaving the lane come
//!    out into free space.
//!
//! Deadlock-free by construction: the earliest waiting robot of all is held by robots
//! inside alone, which all go its opposite way and none of which waits, so they leave and
//! it enters; by induction every robot enters. (Robots that met inside anyway, because
//! one of them started there or was pushed in, are the rules of [`super::passage`]'s: one
//! of the two backs out.)
//!
//! A granted robot flies the lane's centre line ([`Traffic::Enter`]): at a mouth only a
//! third of a robot's width wider than it, the field's repulsion from the mouth's corners
//! slides a robot along the wall face instead of in (`hall-4-w0.42-l4.5-o1`, seed 1: a
//! lone robot passed its mouth for 40 s).

use crate::geometry::{Obstacles, Surface, Vec2};
use crate::situation::Situation;

use super::passage::Widths;
use super::traffic::{lane_through, mouth_ahead, narrow_at};

/// Most lanes one map keeps; a robot meeting more goes on without the queue.
pub(super) const MAX_LANES: usize = 16;

/// A waiting robot keeps its claim while within this of its mouth, m, though its pull
/// no longer points into the lane (it waits beside the mouth).
pub(super) const HOLD_M: f64 = 1.6;

/// Waiting spots lie this far out from the mouth at least, m: a robot leaving the lane has
/// room to come out and turn.
pub(super) const CLEAR_M: f64 = 0.6;

/// The first waiting spot lies this far to the side of the lane's axis, m.
pub(super) const SIDE_M: f64 = 0.55;

/// Spacing of waiting spots, m: above contact (2r) with the shield's margin.
pub(super) const SPACING_M: f64 = 0.35;

/// How nearly along a lane's axis a robot's pull must point for the robot to be queued
/// for it: cos 45°.
const ALONG_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How far ahead along the centre line a granted robot aims, m.
const AHEAD_M: f64 = 0.3;

/// A single-file passage: its centre line from mouth `a` to mouth `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Lane {
    pub(super) a: Vec2,
    pub(super) b: Vec2,
}

impl Lane {
    fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    /// Unit direction from `a` to `b` (x for a lane of no length, a door in a thin wall).
    fn axis(&self) -> Vec2 {
        let d = self.b - self.a;
        let n = d.norm();
        if n > 1e-9 { d / n } else { Vec2::x() }
    }

    /// Whether `p` lies in the lane, or at one of its mouths.
    fn holds(&self, p: &Vec2) -> bool {
        let (axis, d) = (self.axis(), p - self.a);
        let along = d.dot(&axis);
        let off = (d - axis * along).norm();
        along > -0.2 && along < self.length() + 0.2 && off < 0.35
    }

    /// The mouth a robot going `forward` (from `a` to `b`) enters by, and the way in.
    fn entry(&self, forward: bool) -> (Vec2, Vec2) {
        if forward { (self.a, self.axis()) } else { (self.b, -self.axis()) }
    }
}

/// One robot's claim on a lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Claim {
    /// The lane, or none.
    lane: Option<u8>,
    /// Going from the lane's `a` to its `b`.
    forward: bool,
    /// In the lane, not waiting at its mouth.
    inside: bool,
    /// When the robot reached the mouth (the queue's clock): the order of the queue.
    stamp: u64,
    /// When the claim was last renewed: a robot no longer planned (arrived, out of the
    /// snapshot) drops out of every queue.
    seen: u64,
}

/// What the queue asks of a robot this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Traffic {
    /// No lane: the field as it is.
    Go,
    /// Granted, or inside: fly towards `toward`, on the lane's centre line ahead.
    Enter {
        /// The point to fly to.
        toward: Vec2,
    },
    /// Held: fly to `spot`, beside the mouth and clear of the way out, and wait there.
    Wait {
        /// The waiting spot.
        spot: Vec2,
    },
}

/// Every robot's claim, the lanes of the map, and the clock that orders them.
#[derive(Clone, Debug, Default)]
pub(super) struct Queue {
    lanes: heapless::Vec<Lane, MAX_LANES>,
    claims: Vec<Claim>,
    /// One count per decision: it orders arrivals, and a claim not renewed within two
    /// ticks' worth of decisions is stale.
    clock: u64,
    /// The map the lanes were found on, by its number of obstacles.
    map_len: usize,
}

impl Queue {
    /// Makes the claims of robots `0..robots`, so that their ticks allocate nothing.
    pub(super) fn reserve(&mut self, robots: usize) {
        if self.claims.len() < robots {
            self.claims.resize(robots, Claim::default());
        }
    }

    /// The rule for the robot of `s`, pulled along `pull` (unit); `keep_m` is what a
    /// waiting spot keeps from every surface.
    /// `nearest` is the robot's nearest surface.
    pub(super) fn decide(
        &mut self,
        s: &Situation<'_>,
        nearest: Option<&Surface>,
        pull: Vec2,
        w: Widths,
        keep_m: f64,
    ) -> Traffic {
        self.reserve(s.robot + 1);
        self.clock += 1;
        if s.obstacles.items().len() != self.map_len {
            self.lanes.clear();
            self.claims.fill(Claim::default());
            self.map_len = s.obstacles.items().len();
        }
        let me = s.robot;
        let Some((lane, forward, inside)) = self.find(me, s.obstacles, &s.me.position, nearest, pull, w)
        else {
            self.claims[me] = Claim::default();
            return Traffic::Go;
        };
        let old = self.claims[me];
        let stamp = if old.lane == Some(lane) && old.forward == forward { old.stamp } else { self.clock };
        self.claims[me] = Claim { lane: Some(lane), forward, inside, stamp, seen: self.clock };
        let l = self.lanes[usize::from(lane)];
        let (mouth, inward) = l.entry(forward);
        let p = s.me.position;
        let along = (p - mouth).dot(&inward);
        let off = (p - mouth - inward * along).norm();
        let toward = mouth + inward * (along + AHEAD_M - off).clamp(-CLEAR_M, l.length() + AHEAD_M);
        if inside {
            // Across a lane (a robot crossing a short gap sideways) the field steers.
            let aligned = pull.dot(&inward) >= ALONG_COS;
            return if aligned { Traffic::Enter { toward } } else { Traffic::Go };
        }
        match self.held(me) {
            None => Traffic::Enter { toward },
            Some(rank) => Traffic::Wait { spot: spot(s.obstacles, mouth, inward, rank, keep_m) },
        }
    }

    /// The lane robot `me` at `p` pulled along `pull` is in or headed into, which way, and
    /// whether it is inside.
    fn find(
        &mut self,
        me: usize,
        obstacles: &Obstacles,
        p: &Vec2,
        nearest: Option<&Surface>,
        pull: Vec2,
        w: Widths,
    ) -> Option<(u8, bool, bool)> {
        if nearest.is_some_and(|n| narrow_at(obstacles, p, n, w)) {
            let lane = self.lane_at(obstacles, p, w)?;
            let forward = pull.dot(&self.lanes[usize::from(lane)].axis()) >= 0.0;
            return Some((lane, forward, true));
        }
        let clearance_m = nearest.map_or(f64::INFINITY, |n| n.distance);
        if let Some(m) = mouth_ahead(obstacles, p, clearance_m, pull, w) {
            let lane = self.lane_at(obstacles, &m, w)?;
            // Only a robot headed along the lane goes through it: one whose pull crosses
            // a gap (between an obstacle and the fence, say) is not queued for it.
            let along = pull.dot(&self.lanes[usize::from(lane)].axis());
            return (along.abs() >= ALONG_COS).then_some((lane, along > 0.0, false));
        }
        // Waiting beside the mouth, where the pull may miss it.
        let old = self.claims[me];
        let lane = old.lane.filter(|_| !old.inside)?;
        let (mouth, _) = self.lanes.get(usize::from(lane))?.entry(old.forward);
        ((p - mouth).norm() < HOLD_M).then_some((lane, old.forward, false))
    }

    /// The lane at `q` (a point in single file), found from the map the first time.
    fn lane_at(&mut self, obstacles: &Obstacles, q: &Vec2, w: Widths) -> Option<u8> {
        if let Some(k) = self.lanes.iter().position(|l| l.holds(q)) {
            return u8::try_from(k).ok();
        }
        let (a, b) = lane_through(obstacles, q, w)?;
        self.lanes.push(Lane { a, b }).ok()?;
        u8::try_from(self.lanes.len() - 1).ok()
    }

    /// Whether robot `me`, waiting at its mouth, is held: the number of robots waiting
    /// before it on its side if so (its rank), `None` if it may enter.
    fn held(&self, me: usize) -> Option<usize> {
        let mine = self.claims[me];
        let fresh = 2 * self.claims.len() as u64;
        let mut held = false;
        let mut rank = 0;
        for (j, c) in self.claims.iter().enumerate() {
            if j == me || c.lane != mine.lane || self.clock - c.seen > fresh {
                continue;
            }
            let earlier = (c.stamp, j) < (mine.stamp, me);
            if c.forward != mine.forward && (c.inside || earlier) {
                held = true;
            }
            if c.forward == mine.forward && !c.inside && earlier {
                rank += 1;
            }
        }
        held.then_some(rank)
    }
}

/// Waiting spot `rank` at `mouth` (entered along `inward`): out from the mouth and to the
/// side of its axis, the right side first (as the robot faces the mouth), then the left,
/// then straight back; the first that keeps `keep_m` from every surface, or straight back
/// in a room too small for any (the shield keeps the robot off the walls there).
fn spot(obstacles: &Obstacles, mouth: Vec2, inward: Vec2, rank: usize, keep_m: f64) -> Vec2 {
    let k = rank as f64;
    let out = -inward;
    let right = Vec2::new(inward.y, -inward.x);
    let back = mouth + out * (CLEAR_M + 0.5 * SPACING_M * k);
    let side = SIDE_M + SPACING_M * k;
    let straight = mouth + out * (CLEAR_M + SIDE_M + SPACING_M * k);
    [back + right * side, back - right * side, straight]
        .into_iter()
        .find(|p| obstacles.nearest(p).is_none_or(|n| n.distance >= keep_m))
        .unwrap_or(straight)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;
    use crate::situation::RobotState;

    const WIDTHS: Widths = Widths { passage_m: 0.8, single_file_m: 0.51, meeting_m: 0.15 };
    const KEEP_M: f64 = 0.18;

    /// A corridor 0.4 m wide along x from −2 to 2 in a 10 m room.
    fn corridor() -> Obstacles {
        let wall = |sign: f64| Obstacle::Rect {
            center: Vec2::new(0.0, sign * 1.2),
            half_extents: Vec2::new(2.0, 1.0),
            yaw: 0.0,
        };
        Obstacles::new(vec![
            wall(1.0),
            wall(-1.0),
            Obstacle::Border { min: Vec2::repeat(-5.0), max: Vec2::repeat(5.0) },
        ])
    }

    /// Robot `robot` at `at`, pulled along `pull`.
    fn ask(q: &mut Queue, map: &Obstacles, robot: usize, at: Vec2, pull: Vec2) -> Traffic {
        let goal = at + pull * 5.0;
        let s = Situation { robot, me: RobotState::facing(at, goal), goal, obstacles: map, others: &[] };
        q.decide(&s, map.nearest(&at).as_ref(), pull, WIDTHS, KEEP_M)
    }

    const WEST: Vec2 = Vec2::new(-2.5, 0.0);
    const EAST: Vec2 = Vec2::new(2.5, 0.0);

    fn enters(t: Traffic) -> bool {
        matches!(t, Traffic::Enter { .. })
    }

    /// Rule 1: whoever reaches its mouth first has the lane; the other side waits, and
    /// a robot behind the first on its side follows it in.
    #[test]
    fn the_first_to_reach_a_mouth_has_the_lane_and_its_side_follows() {
        let (map, mut q) = (corridor(), Queue::default());
        q.reserve(3);
        assert!(enters(ask(&mut q, &map, 1, EAST, -Vec2::x())), "first at the east mouth");
        // A second robot at the east mouth goes the same way: it follows.
        assert!(enters(ask(&mut q, &map, 2, EAST + Vec2::new(0.1, 0.0), -Vec2::x())));
        let west = ask(&mut q, &map, 0, WEST, Vec2::x());
        assert!(matches!(west, Traffic::Wait { .. }), "{west:?}");
        // The same decisions the next tick, in another order: the order is kept.
        assert!(enters(ask(&mut q, &map, 2, EAST + Vec2::new(0.1, 0.0), -Vec2::x())));
        assert!(matches!(ask(&mut q, &map, 0, WEST, Vec2::x()), Traffic::Wait { .. }));
        assert!(enters(ask(&mut q, &map, 1, EAST, -Vec2::x())));
        // A granted robot flies the centre line: from off it, towards it and in.
        let Traffic::Enter { toward } = ask(&mut q, &map, 1, Vec2::new(2.4, 0.15), -Vec2::x()) else {
            panic!("granted")
        };
        assert!(toward.y.abs() < 1e-9 && toward.x < 2.4, "{toward}");
    }

    /// Rule 2: the robot waiting on the other side goes once the lane is empty: when the
    /// last robot inside has left, or is no longer planned (it arrived).
    #[test]
    fn the_direction_switches_when_the_lane_empties() {
        let (map, mut q) = (corridor(), Queue::default());
        q.reserve(2);
        assert!(enters(ask(&mut q, &map, 1, Vec2::new(0.5, 0.0), -Vec2::x())), "inside");
        assert!(matches!(ask(&mut q, &map, 0, WEST, Vec2::x()), Traffic::Wait { .. }));
        // Still inside, near the west mouth: the west robot still waits.
        assert!(enters(ask(&mut q, &map, 1, Vec2::new(-1.8, 0.0), -Vec2::x())));
        assert!(matches!(ask(&mut q, &map, 0, WEST, Vec2::x()), Traffic::Wait { .. }));
        // Out, and off to its goal: the lane is the west robot's.
        assert_eq!(ask(&mut q, &map, 1, Vec2::new(-3.0, 1.5), Vec2::new(-1.0, 1.0).normalize()), Traffic::Go);
        assert!(enters(ask(&mut q, &map, 0, WEST, Vec2::x())));
        // A robot that stops being planned inside drops out after two ticks' worth.
        let (map, mut q) = (corridor(), Queue::default());
        q.reserve(2);
        ask(&mut q, &map, 1, Vec2::new(0.5, 0.0), -Vec2::x());
        let waits: Vec<bool> =
            (0..6).map(|_| matches!(ask(&mut q, &map, 0, WEST, Vec2::x()), Traffic::Wait { .. })).collect();
        assert_eq!(waits, [true, true, true, true, false, false]);
    }

    /// Rule 3: a stream into the lane is cut at the first robot that reaches the mouth
    /// after one waiting on the other side, so the other side's turn comes.
    #[test]
    fn a_continuous_stream_does_not_starve_the_other_side() {
        let (map, mut q) = (corridor(), Queue::default());
        q.reserve(4);
        // Robot 0 streams in from the east; robot 3 then waits at the west mouth.
        assert!(enters(ask(&mut q, &map, 0, Vec2::new(1.0, 0.0), -Vec2::x())));
        assert!(matches!(ask(&mut q, &map, 3, WEST, Vec2::x()), Traffic::Wait { .. }));
        // Robots 1 and 2 reach the east mouth after robot 3: they wait for it.
        for robot in [1, 2] {
            let t = ask(&mut q, &map, robot, EAST + Vec2::new(0.1 * robot as f64, 0.0), -Vec2::x());
            assert!(matches!(t, Traffic::Wait { .. }), "robot {robot}: {t:?}");
        }
        // Robot 0 leaves: robot 3 goes, robots 1 and 2 wait until it is through.
        ask(&mut q, &map, 0, Vec2::new(-3.0, -1.5), Vec2::new(-1.0, -1.0).normalize());
        assert!(enters(ask(&mut q, &map, 3, WEST, Vec2::x())));
        assert!(matches!(ask(&mut q, &map, 1, EAST, -Vec2::x()), Traffic::Wait { .. }));
        assert!(enters(ask(&mut q, &map, 3, Vec2::new(0.0, 0.0), Vec2::x())));
        assert!(matches!(ask(&mut q, &map, 2, EAST + Vec2::new(0.2, 0.0), -Vec2::x()), Traffic::Wait { .. }));
        ask(&mut q, &map, 3, Vec2::new(3.0, 1.5), Vec2::new(1.0, 1.0).normalize());
        assert!(enters(ask(&mut q, &map, 1, EAST, -Vec2::x())));
        assert!(enters(ask(&mut q, &map, 2, EAST + Vec2::new(0.2, 0.0), -Vec2::x())));
    }

    /// Rule 4: waiting robots wait off the lane's axis and out from its mouth, each at a
    /// spot of its own, clear of the walls, so the way out stays free.
    #[test]
    fn waiting_spots_are_clear_of_the_way_out() {
        let (map, mut q) = (corridor(), Queue::default());
        q.reserve(5);
        assert!(enters(ask(&mut q, &map, 0, Vec2::new(-1.0, 0.0), -Vec2::x())));
        let spots: Vec<Vec2> = (1..5)
            .map(|robot| {
                match ask(&mut q, &map, robot, WEST + Vec2::new(0.05 * robot as f64, 0.0), Vec2::x()) {
                    Traffic::Wait { spot } => spot,
                    other => panic!("robot {robot}: {other:?}"),
                }
            })
            .collect();
        let mouth_x = -2.0;
        for (k, p) in spots.iter().enumerate() {
            assert!(p.x <= mouth_x - CLEAR_M + 0.11, "rank {k} out from the mouth: {p}");
            assert!(p.y.abs() >= SIDE_M - 1e-9, "rank {k} off the axis: {p}");
            assert!(map.nearest(p).is_some_and(|n| n.distance >= KEEP_M), "rank {k} clear: {p}");
            for q in &spots[..k] {
                assert!((p - q).norm() >= SPACING_M - 1e-9, "rank {k} apart: {p} {q}");
            }
        }
        // The first spot is on the right as the robot faces the mouth (−y going east).
        assert!(spots[0].y < 0.0, "{spots:?}");
    }
}
