//! The rules for narrow passages (docs/rpf.md, "Narrow passages"): what the product
//! planner does where two surfaces face each other across a robot.
//!
//! The paper's field repels a robot from its nearest surface only. Between two walls the
//! nearest one flips as the robot crosses the middle, so the field holds it on the centre
//! line, hard (0.25 m from a wall, η = 0.1 repels several times the unit attraction), and
//! zigzags it there. Three consequences, three rules:
//!
//! * **Two robots meeting** in a passage wide enough for both stop nose to nose, and a
//!   detour's turn cannot move either off the line: the walls push it back within a tick.
//!   ORCA passes such a pair by stepping both aside. So does [`Passage::KeepRight`]: each
//!   leaves the walls to the safety layer and turns right, so they step to opposite sides.
//! * **In single file** (a passage narrower than two robots side by side with the shield's
//!   clearances) nobody can step aside: exactly one of the two gives way
//!   ([`Passage::GiveWay`]). It backs out as long as the other comes on, then steps aside
//!   off the passage's mouth, its field whole all the while, so walls, obstacles and the
//!   arena's border still turn it (a first version backed straight out with the field off
//!   and, in the station's room, ran a drone into the geofence: docs/rpf.md).
//! * **In single file** the zigzag between the walls leaves a robot a fifth of its speed
//!   along the passage: in a long one, [`facing_wall`] gives the rpf field the facing
//!   wall's repulsion too, so the two cancel on the centre line.

use crate::geometry::{Obstacles, Surface, Vec2};
use crate::params::Params;
use crate::situation::{RobotState, Situation};

/// How far off the goal's direction another robot still counts as ahead: cos 45°.
const AHEAD_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How nearly opposite two surfaces must face to make a passage: cos 135° and beyond.
const FACING_COS: f64 = -std::f64::consts::FRAC_1_SQRT_2;

/// What the rules for passages ask of a robot this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Passage {
    /// Nothing: no robot met in a passage.
    Free,
    /// Met another in a passage wide enough to pass in: drop the walls, turn right.
    KeepRight,
    /// Met another coming its way in single file, and this robot is the one that gives
    /// way: its field pulls it along `pull` (unit) instead of to its goal.
    GiveWay {
        /// Away from the other while this robot is in single file itself; once out of the
        /// passage, to its right as it faces the other, off the passage's mouth.
        pull: Vec2,
    },
}

/// The widths the rules work with, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Widths {
    /// Below this two facing surfaces make a passage (0 switches every rule off).
    pub(super) passage_m: f64,
    /// Below this two robots cannot pass each other side by side (the shield's clearances
    /// and separation): single file.
    pub(super) single_file_m: f64,
    /// A robot ahead within this of contact is met.
    pub(super) meeting_m: f64,
}

impl Widths {
    /// Single file never exceeds a passage, so `passage_m = 0` switches single file off too.
    pub(super) fn single_file(&self) -> f64 {
        self.single_file_m.min(self.passage_m)
    }
}

/// The rule for meetings for the robot of `s`; `nearest` is its nearest surface.
///
/// A robot meets another when that one is ahead (within 45° of the goal's direction) within
/// `meeting_m` of contact, and the robot is in a passage. In single file one of the two
/// gives way ([`gives_way`]) while either of them is in single file and the other is
/// headed its way: it backs out as far as the other comes on, and no further, because a
/// robot that stops following (it left the passage, turned off, arrived) is no longer
/// given way to. A robot that follows another out of a passage is not headed at it, so a
/// queue behind the one giving way backs out with it and a queue behind the other follows.
pub(super) fn meeting(params: &Params, s: &Situation<'_>, nearest: Option<&Surface>, w: Widths) -> Passage {
    let Some(other) = robot_ahead(params, s, w.meeting_m) else { return Passage::Free };
    let width = nearest.and_then(|n| facing(s.obstacles, &s.me.position, n, w.passage_m)).map(|(w, _)| w);
    let me_single = width.is_some_and(|v| v < w.single_file());
    let other_single = in_single_file(s.obstacles, &other.position, w);
    if me_single || other_single {
        let away = s.me.position - other.position;
        let apart_m = away.norm();
        // Headed its way at all: a robot stalled nose to nose, its heading nudged by the
        // shield, still counts; one that follows this robot out of the passage does not.
        let coming = other.direction().dot(&away) > 0.0;
        if !(coming && apart_m > 0.0 && gives_way(&s.me.position, &other.position)) {
            return Passage::Free;
        }
        let away = away / apart_m;
        // Facing the other (along −away), its right is (−away.y, away.x).
        let pull = if me_single { away } else { Vec2::new(-away.y, away.x) };
        Passage::GiveWay { pull }
    } else if width.is_some() {
        Passage::KeepRight
    } else {
        Passage::Free
    }
}

/// The direction whose order decides who gives way: 0.3 rad off the x axis, so that no
/// passage along either axis or a diagonal runs square to it.
const ORDER: Vec2 = Vec2::new(0.955_336_489_125_606, 0.295_520_206_661_339_6);

/// Whether the robot at `me` gives way to the one at `other`: exactly one of the two does,
/// the same one whichever of them asks, and the same one while both move along a passage
/// (the order is by position along a fixed direction, [`ORDER`], which only a passage at
/// right angles to it would leave undecided).
fn gives_way(me: &Vec2, other: &Vec2) -> bool {
    me.dot(&ORDER) < other.dot(&ORDER)
}

/// The wall facing `nearest` across a robot in single file, as a surface of its own, where
/// the passage is long: still single file [`LONG_M`] ahead and behind along it.
///
/// Only a long passage needs it (the crawl it removes costs time over metres of corridor),
/// and a short gap must not have it: between two round or cornered obstacles (the lamp
/// stand and the box of the station's room) the second repulsion turned robots away from
/// the gap and round the far side of the box, where an arrived drone shut them in.
pub(super) fn facing_wall(s: &Situation<'_>, nearest: Option<&Surface>, w: Widths) -> Option<Surface> {
    let near = nearest?;
    let (_, wall) = facing(s.obstacles, &s.me.position, near, w.single_file())?;
    let along = Vec2::new(-near.normal.y, near.normal.x) * LONG_M;
    let p = s.me.position;
    (in_single_file(s.obstacles, &(p + along), w) && in_single_file(s.obstacles, &(p - along), w))
        .then_some(wall)
}

/// Whether a robot at `p` is in single file: its nearest surface and one facing it across
/// `p` closer together than single-file width.
pub(super) fn in_single_file(obstacles: &Obstacles, p: &Vec2, w: Widths) -> bool {
    obstacles.nearest(p).is_some_and(|n| facing(obstacles, p, &n, w.single_file()).is_some())
}

/// How far along a single-file passage it must go on either side of a robot for both walls
/// to repel it, m: two robot radii at the paper's r.
const LONG_M: f64 = 0.2;

/// The nearest robot within `meeting_m` of contact, within 45° of the goal's direction.
fn robot_ahead<'s>(params: &Params, s: &Situation<'s>, meeting_m: f64) -> Option<&'s RobotState> {
    let to_goal = s.goal - s.me.position;
    let goal_m = to_goal.norm();
    if goal_m == 0.0 {
        return None;
    }
    let reach = 2.0 * params.safety_radius + meeting_m;
    let mut best: Option<(f64, &RobotState)> = None;
    for o in s.others {
        let d = o.position - s.me.position;
        let n = d.norm();
        if n > 0.0 && n < reach && d.dot(&to_goal) > AHEAD_COS * n * goal_m && best.is_none_or(|(b, _)| n < b)
        {
            best = Some((n, o));
        }
    }
    best.map(|(_, o)| o)
}

/// The surface facing `near` across `p` that is nearest to it, if the two are closer
/// together than `below_m`: the passage's width at `p`, and that surface.
pub(super) fn facing(
    obstacles: &Obstacles,
    p: &Vec2,
    near: &Surface,
    below_m: f64,
) -> Option<(f64, Surface)> {
    // Most ticks, in the open: nothing to look for.
    if near.distance >= below_m {
        return None;
    }
    let mut best: Option<(f64, Surface)> = None;
    obstacles.supporting(p, below_m, |normal, distance| {
        let w = distance + near.distance;
        if normal.dot(&near.normal) < FACING_COS && w < below_m && best.is_none_or(|(b, _)| w < b) {
            best = Some((w, Surface { point: p - normal * distance, distance, normal }));
        }
    });
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;

    const WIDTHS: Widths = Widths { passage_m: 0.8, single_file_m: 0.46, meeting_m: 0.15 };

    /// A corridor `width` m wide along x, from x = −2 to 2, inside a 10 m room.
    fn corridor(width: f64) -> Obstacles {
        let wall = |sign: f64| Obstacle::Rect {
            center: Vec2::new(0.0, sign * (width / 2.0 + 1.0)),
            half_extents: Vec2::new(2.0, 1.0),
            yaw: 0.0,
        };
        Obstacles::new(vec![
            wall(1.0),
            wall(-1.0),
            Obstacle::Border { min: Vec2::new(-5.0, -5.0), max: Vec2::new(5.0, 5.0) },
        ])
    }

    fn rule(obstacles: &Obstacles, me: Vec2, other: Vec2, goal: Vec2) -> Passage {
        let params = Params::default();
        let others = [RobotState::facing(other, me)];
        let s = Situation { robot: 0, me: RobotState::facing(me, goal), goal, obstacles, others: &others };
        meeting(&params, &s, obstacles.nearest(&me).as_ref(), WIDTHS)
    }

    #[test]
    fn two_robots_nose_to_nose_in_a_corridor_keep_right() {
        let c = corridor(0.6);
        let goal = Vec2::new(3.0, 0.0);
        assert_eq!(rule(&c, Vec2::new(-0.3, 0.0), Vec2::new(-0.06, 0.02), goal), Passage::KeepRight);
        // Off the centre line, both walls still count.
        assert_eq!(rule(&c, Vec2::new(-0.3, 0.12), Vec2::new(-0.06, 0.05), goal), Passage::KeepRight);
    }

    #[test]
    fn a_robot_behind_far_off_or_out_of_the_passage_is_not_a_meeting() {
        let c = corridor(0.6);
        let goal = Vec2::new(3.0, 0.0);
        // Behind, and ahead but beyond the meeting distance.
        assert_eq!(rule(&c, Vec2::new(-0.3, 0.0), Vec2::new(-0.55, 0.0), goal), Passage::Free);
        assert_eq!(rule(&c, Vec2::new(-0.3, 0.0), Vec2::new(0.1, 0.0), goal), Passage::Free);
        // A corridor wider than the passage width.
        assert_eq!(rule(&corridor(1.2), Vec2::new(-0.3, 0.0), Vec2::new(-0.06, 0.0), goal), Passage::Free);
        // In front of the corridor's mouth, in a queue against the wall face: one surface.
        assert_eq!(rule(&c, Vec2::new(-2.3, 0.6), Vec2::new(-2.06, 0.6), Vec2::new(3.0, 0.6)), Passage::Free);
        // In the open.
        assert_eq!(rule(&Obstacles::none(), Vec2::zeros(), Vec2::new(0.24, 0.0), goal), Passage::Free);
    }

    /// In a corridor 0.4 m wide exactly one of two robots nose to nose gives way, whichever
    /// asks, along either axis and along a diagonal; it backs away from the other while it
    /// is in the corridor and steps to its right once out, while the other still comes on.
    #[test]
    fn in_single_file_exactly_one_of_two_gives_way() {
        let c = corridor(0.4);
        let (a, b) = (Vec2::new(-0.3, 0.01), Vec2::new(-0.06, -0.01));
        let ra = rule(&c, a, b, Vec2::new(3.0, 0.0));
        let rb = rule(&c, b, a, Vec2::new(-3.0, 0.0));
        let back = (a - b).normalize();
        assert!(matches!(ra, Passage::GiveWay { pull } if (pull - back).norm() < 1e-12), "{ra:?}");
        assert_eq!(rb, Passage::Free);
        // The same corridor turned by 90° and by 45°: still exactly one of the two.
        for angle in [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_4] {
            let (sin, cos) = f64::sin_cos(angle);
            let turn = |v: Vec2| Vec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y);
            let t = Obstacles::new(
                [1.0, -1.0]
                    .map(|sign: f64| Obstacle::Rect {
                        center: turn(Vec2::new(0.0, sign * 1.2)),
                        half_extents: Vec2::new(2.0, 1.0),
                        yaw: angle,
                    })
                    .to_vec(),
            );
            let ga = rule(&t, turn(a), turn(b), turn(Vec2::new(3.0, 0.0)));
            let gb = rule(&t, turn(b), turn(a), turn(Vec2::new(-3.0, 0.0)));
            assert!(
                matches!(ga, Passage::GiveWay { .. }) != matches!(gb, Passage::GiveWay { .. }),
                "{angle}: {ga:?} {gb:?}"
            );
        }
        // Backed out past the mouth (in no passage itself) while the other still comes on:
        // a step to its right, facing the other (here the −y side).
        assert_eq!(
            rule(&c, Vec2::new(-2.2, 0.0), Vec2::new(-1.96, 0.0), Vec2::new(3.0, 0.0)),
            Passage::GiveWay { pull: Vec2::new(0.0, -1.0) }
        );
    }

    /// A robot is given way to only while it comes on: one that turned away (it follows
    /// its own queue out, or backs out itself) is not, so a queue behind the robot that
    /// gives way backs out with it, and a queue behind the other simply follows.
    #[test]
    fn a_robot_headed_away_is_not_given_way_to() {
        let c = corridor(0.4);
        let params = Params::default();
        let (me, other, goal) = (Vec2::new(-0.3, 0.0), Vec2::new(-0.06, 0.0), Vec2::new(3.0, 0.0));
        let leaving = [RobotState::facing(other, Vec2::new(3.0, 0.0))];
        let s =
            Situation { robot: 0, me: RobotState::facing(me, goal), goal, obstacles: &c, others: &leaving };
        assert_eq!(meeting(&params, &s, c.nearest(&me).as_ref(), WIDTHS), Passage::Free);
    }

    /// The facing wall's repulsion cancels the nearest one's on the centre line of a single
    /// file passage, and there is none in a wider one.
    #[test]
    fn in_single_file_the_facing_wall_is_the_mirror_of_the_nearest() {
        let (narrow, wide) = (corridor(0.4), corridor(0.6));
        let me = RobotState::facing(Vec2::new(0.0, 0.02), Vec2::new(3.0, 0.0));
        let s = Situation { robot: 0, me, goal: Vec2::new(3.0, 0.0), obstacles: &narrow, others: &[] };
        let near = narrow.nearest(&me.position);
        let wall = facing_wall(&s, near.as_ref(), WIDTHS).expect("a facing wall");
        let near = near.unwrap();
        assert!((wall.distance - 0.22).abs() < 1e-12 && (near.distance - 0.18).abs() < 1e-12);
        assert!((wall.normal + near.normal).norm() < 1e-12, "{wall:?} {near:?}");
        let s = Situation { obstacles: &wide, ..s };
        assert!(facing_wall(&s, wide.nearest(&me.position).as_ref(), WIDTHS).is_none());
        // A gap as narrow between two cylinders is single file only where it is narrowest:
        // too short for the second wall.
        let posts = Obstacles::new(
            [1.0, -1.0]
                .map(|sign: f64| Obstacle::Circle { center: Vec2::new(0.0, sign * 0.4), radius: 0.2 })
                .to_vec(),
        );
        let s = Situation { obstacles: &posts, ..s };
        let near = posts.nearest(&me.position);
        assert!(near.is_some_and(|n| facing(&posts, &me.position, &n, WIDTHS.single_file()).is_some()));
        assert!(facing_wall(&s, near.as_ref(), WIDTHS).is_none());
    }
}
