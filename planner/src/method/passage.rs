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
//!   ([`Passage::GiveWay`]) and backs out until the other is out of the passage.
//! * **In single file** the zigzag between the walls leaves a robot a fifth of its speed
//!   along the passage: [`facing_wall`] gives the rpf field the facing wall's repulsion too,
//!   so the two cancel on the centre line.

use crate::geometry::{Obstacles, Surface, Vec2};
use crate::params::Params;
use crate::situation::Situation;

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
    /// Met another in single file, and this robot is the one that backs out: move straight
    /// away from the robot at `from`.
    GiveWay {
        /// The robot given way to.
        from: Vec2,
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
    fn single_file(&self) -> f64 {
        self.single_file_m.min(self.passage_m)
    }
}

/// The rule for meetings for the robot of `s`; `nearest` is its nearest surface.
///
/// A robot meets another when that one is ahead (within 45° of the goal's direction) within
/// `meeting_m` of contact, and the robot is in a passage. In single file one of the two
/// gives way ([`gives_way`]) for as long as either of them is in single file, so it backs
/// out of the passage's end and lets the other out before it tries again.
pub(super) fn meeting(params: &Params, s: &Situation<'_>, nearest: Option<&Surface>, w: Widths) -> Passage {
    let Some(other) = robot_ahead(params, s, w.meeting_m) else { return Passage::Free };
    let width = nearest.and_then(|n| facing(s.obstacles, &s.me.position, n, w.passage_m)).map(|(w, _)| w);
    let single_file = width.is_some_and(|v| v < w.single_file())
        || s.obstacles
            .nearest(&other)
            .is_some_and(|n| facing(s.obstacles, &other, &n, w.single_file()).is_some());
    if single_file {
        if gives_way(&s.me.position, &other) { Passage::GiveWay { from: other } } else { Passage::Free }
    } else if width.is_some() {
        Passage::KeepRight
    } else {
        Passage::Free
    }
}

/// Whether the robot at `me` gives way to the one at `other`: exactly one of the two does,
/// the same one whichever of them asks. The order is by position along the axis the two
/// are most apart on, which in single file is the passage's, so it holds while both move
/// along it.
fn gives_way(me: &Vec2, other: &Vec2) -> bool {
    let d = other - me;
    if d.x.abs() >= d.y.abs() { me.x < other.x } else { me.y < other.y }
}

/// The wall facing `nearest` across a robot in single file, as a surface of its own.
pub(super) fn facing_wall(s: &Situation<'_>, nearest: Option<&Surface>, w: Widths) -> Option<Surface> {
    let near = nearest?;
    facing(s.obstacles, &s.me.position, near, w.single_file()).map(|(_, wall)| wall)
}

/// The nearest robot within `meeting_m` of contact, within 45° of the goal's direction.
fn robot_ahead(params: &Params, s: &Situation<'_>, meeting_m: f64) -> Option<Vec2> {
    let to_goal = s.goal - s.me.position;
    let goal_m = to_goal.norm();
    if goal_m == 0.0 {
        return None;
    }
    let reach = 2.0 * params.safety_radius + meeting_m;
    let mut best: Option<(f64, Vec2)> = None;
    for o in s.others {
        let d = o.position - s.me.position;
        let n = d.norm();
        if n > 0.0 && n < reach && d.dot(&to_goal) > AHEAD_COS * n * goal_m && best.is_none_or(|(b, _)| n < b)
        {
            best = Some((n, o.position));
        }
    }
    best.map(|(_, p)| p)
}

/// The surface facing `near` across `p` that is nearest to it, if the two are closer
/// together than `below_m`: the passage's width at `p`, and that surface.
fn facing(obstacles: &Obstacles, p: &Vec2, near: &Surface, below_m: f64) -> Option<(f64, Surface)> {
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
    use crate::situation::RobotState;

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
    /// asks, along either axis; still so when the one giving way has backed out of the
    /// corridor and the other is still in it.
    #[test]
    fn in_single_file_exactly_one_of_two_gives_way() {
        let c = corridor(0.4);
        let (a, b) = (Vec2::new(-0.3, 0.01), Vec2::new(-0.06, -0.01));
        let ra = rule(&c, a, b, Vec2::new(3.0, 0.0));
        let rb = rule(&c, b, a, Vec2::new(-3.0, 0.0));
        assert_eq!(ra, Passage::GiveWay { from: b });
        assert_eq!(rb, Passage::Free);
        // The same corridor turned a right angle: the order follows the long axis.
        let turn = |v: Vec2| Vec2::new(-v.y, v.x);
        let t = Obstacles::new(
            [1.0, -1.0]
                .map(|sign: f64| Obstacle::Rect {
                    center: Vec2::new(sign * 1.2, 0.0),
                    half_extents: Vec2::new(1.0, 2.0),
                    yaw: 0.0,
                })
                .to_vec(),
        );
        let ga = rule(&t, turn(a), turn(b), Vec2::new(0.0, 3.0));
        let gb = rule(&t, turn(b), turn(a), Vec2::new(0.0, -3.0));
        assert!(
            matches!(ga, Passage::GiveWay { .. }) != matches!(gb, Passage::GiveWay { .. }),
            "{ga:?} {gb:?}"
        );
        // Backed out past the mouth (in no passage itself), still giving way to the other in it.
        assert_eq!(
            rule(&c, Vec2::new(-2.2, 0.0), Vec2::new(-1.96, 0.0), Vec2::new(3.0, 0.0)),
            Passage::GiveWay { from: Vec2::new(-1.96, 0.0) }
        );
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
    }
}
