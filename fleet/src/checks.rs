//! The checks across entries: duplicates, radio channel spacing and ids, the arena's geometry
//! and the radio budget. Each pushes one diagnostic per problem, at the entry that repeats or
//! breaks the rule, naming the other party.

use std::collections::HashMap;
use std::hash::Hash;
use std::ops::Range;

use crate::budget::{self, RadioLoad};
use crate::build::Spans;
use crate::diagnostic::Diagnostic;
use crate::fleet::{Fleet, RigidBody};
use crate::geofence::Geofence;
use crate::manoeuvre::{LAND_CONFIRM_S, LAND_SPEED, TAKEOFF_SPEED};
use crate::uri::DroneUri;
use rpf_planner::Vec2;

/// Runs every cross check.
pub(crate) fn run(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    radios(fleet, spans, out);
    duplicates(fleet, spans, out);
    geometry(fleet, spans, out);
    climbs(fleet, spans, out);
    radio_budget(fleet, spans, out);
    if fleet.enabled().next().is_none()
        && let Some(s) = spans.drones.first()
    {
        out.push(
            Diagnostic::error(s.name.clone(), "no drone is enabled")
                .help("set enabled = true on at least one [[drone]]"),
        );
    }
}

/// Reports each key seen before, at its second occurrence; `what(key, first owner, owner)`
/// gives the message and help, or `None` when another check already reports the clash.
fn unique<K: Eq + Hash>(
    items: impl IntoIterator<Item = (K, Range<usize>, String)>,
    out: &mut Vec<Diagnostic>,
    what: impl Fn(&K, &str, &str) -> Option<(String, String)>,
) {
    let mut seen: HashMap<K, String> = HashMap::new();
    for (key, span, owner) in items {
        if let Some(first) = seen.get(&key) {
            if let Some((message, help)) = what(&key, first, &owner) {
                out.push(Diagnostic::error(span, message).help(help));
            }
        } else {
            seen.insert(key, owner);
        }
    }
}

fn radios(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let rs = fleet.radios.iter().zip(&spans.radios).enumerate();
    unique(rs.clone().map(|(i, (r, s))| (r.dongle, s.dongle.clone(), i.to_string())), out, |dongle, _, _| {
        Some((
            format!("dongle {dongle} is listed twice"),
            "a dongle stays on one channel; give each [[radio]] its own dongle index".into(),
        ))
    });
    for (i, (a, sa)) in rs.clone() {
        for (b, _) in fleet.radios[..i].iter().zip(&spans.radios) {
            if a.dongle == b.dongle {
                continue;
            }
            let spacing = a.datarate.min_channel_spacing().max(b.datarate.min_channel_spacing());
            if a.channel.abs_diff(b.channel) < spacing {
                out.push(
                    Diagnostic::error(sa.channel.clone(), format!(
                        "channel {} is within {} MHz of dongle {}'s channel {}; at {} the radios interfere",
                        a.channel, spacing - 1, b.dongle, b.channel, a.datarate
                    ))
                    .help(format!(
                        "keep channels of {} radios at least {spacing} apart (docs/fleet.md, channel spacing), e.g. channel = {}",
                        a.datarate,
                        suggest_channel(fleet, spacing)
                    )),
                );
            }
        }
        if fleet.on_radio(i).next().is_none() {
            out.push(
                Diagnostic::warning(
                    sa.table.clone(),
                    format!("no enabled drone uses dongle {} on channel {}", a.dongle, a.channel),
                )
                .help("remove the [[radio]] or point a drone's URI at it"),
            );
        }
    }
}

/// The highest in-band channel at least `spacing` from every radio's.
fn suggest_channel(fleet: &Fleet, spacing: u8) -> u8 {
    let top = crate::build::MAX_BAND_CHANNEL;
    (0..=top).rev().find(|c| fleet.radios.iter().all(|r| r.channel.abs_diff(*c) >= spacing)).unwrap_or(top)
}

fn duplicates(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let all = || fleet.drones.iter().zip(&spans.drones);
    unique(all().map(|(d, s)| (d.name.clone(), s.name.clone(), d.name.clone())), out, |name, _, _| {
        Some((format!("drone name \"{name}\" is used twice"), "give every [[drone]] its own name".into()))
    });
    // URIs, addresses and rigid bodies only matter among drones that fly: a spare may keep
    // the address of the drone it stands in for.
    let flying: Vec<_> = all().filter(|(d, s)| d.enabled && s.link_ok).collect();
    // At most one report per drone, the most specific: the same URI, the same address
    // through another dongle, or (with packed broadcasts) the same last address byte; each
    // looked up among the drones before it, so the check is linear in the drones.
    let mut uris: HashMap<(u8, u8, u64), &str> = HashMap::new();
    let mut addresses: HashMap<(u8, u64), &str> = HashMap::new();
    let mut ids: HashMap<(u8, u8), &str> = HashMap::new();
    let mut ports: HashMap<std::net::SocketAddr, &str> = HashMap::new();
    for (b, sb) in &flying {
        let ub = match &b.uri {
            DroneUri::Radio(u) => u,
            DroneUri::Udp(u) => {
                if let Some(a) = ports.get(&u.addr) {
                    let message = format!("URI {u} is also drone \"{a}\"'s");
                    let help =
                        "each simulated drone listens on its own port (rpf sim --serve: base port + n)";
                    out.push(Diagnostic::error(sb.uri.clone(), message).help(help));
                }
                ports.entry(u.addr).or_insert(&b.name);
                continue;
            }
        };
        let clash = if let Some(a) = uris.get(&(ub.channel, ub.dongle, ub.address)) {
            Some((
                format!("URI {ub} is also drone \"{a}\"'s"),
                "each drone needs its own radio address; set one with cfclient".to_owned(),
            ))
        } else if let Some(a) = addresses.get(&(ub.channel, ub.address)) {
            Some((
                format!(
                    "address {:010X} on channel {} is also drone \"{a}\"'s (through another dongle)",
                    ub.address, ub.channel
                ),
                "two dongles cannot talk to one drone; give each drone its own address".to_owned(),
            ))
        } else {
            // Packed broadcasts address a drone by the last byte of its address (crtp.md §4).
            ids.get(&(ub.channel, ub.id())).filter(|_| b.radio.and_then(|r| fleet.radios.get(r)).is_some_and(|r| r.pose_broadcast)).map(|a| {
                (
                    format!(
                        "address ends in {:02X} like drone \"{a}\"'s on channel {}: packed pose broadcasts would reach both",
                        ub.id(),
                        ub.channel
                    ),
                    "the firmware takes the address's last byte as its id; make the last bytes differ on one channel"
                        .to_owned(),
                )
            })
        };
        if let Some((message, help)) = clash {
            out.push(Diagnostic::error(sb.uri.clone(), message).help(help));
        }
        uris.entry((ub.channel, ub.dongle, ub.address)).or_insert(&b.name);
        addresses.entry((ub.channel, ub.address)).or_insert(&b.name);
        ids.entry((ub.channel, ub.id())).or_insert(&b.name);
    }
    let bodies = || all().filter(|(d, _)| d.enabled);
    unique(
        bodies().map(|(d, s)| (d.rigid_body.clone(), s.rigid_body.clone(), d.name.clone())),
        out,
        |rb, first, owner| {
            // Two drones of one name share the default rigid body; the name check reports that.
            if first == owner {
                return None;
            }
            let rb = match rb {
                RigidBody::Name(n) => format!("rigid body \"{n}\""),
                RigidBody::Id(i) => format!("rigid body id {i}"),
            };
            Some((
                format!("{rb} is also drone \"{first}\"'s"),
                "each drone needs its own Motive rigid body (by default its name)".into(),
            ))
        },
    );
}

/// The arena's geometry: heights under the geofence's top, then every start and goal inside
/// the geofence and clear of obstacles, then the drones apart where they stand together.
fn geometry(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    heights(fleet, spans, out);
    places(fleet, spans, out);
    separations(fleet, spans, out);
    pads(fleet, spans, out);
}

/// A warning for each goal within `min_separation` of another enabled drone's start: the
/// fleet swaps places as long as that drone takes off, but one refused on its pad blocks
/// the goal, and the drone flying there lands short after `stall_after_s`.
fn pads(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let safety = &fleet.safety;
    let enabled: Vec<_> = fleet.drones.iter().zip(&spans.drones).filter(|(d, _)| d.enabled).collect();
    let mut starts = Grid::new(safety.min_separation);
    for (j, (b, _)) in enabled.iter().enumerate() {
        starts.insert(b.start, j);
    }
    for (i, (a, sa)) in enabled.iter().enumerate() {
        let many = a.legs.len() > 1;
        for (k, (goal, span)) in a.legs.iter().zip(&sa.legs).enumerate() {
            let Some(j) = starts.first_within_but(*goal, |j| enabled[j].0.start, i) else { continue };
            let b = enabled[j].0;
            let what = if many { format!("goal {}", k + 1) } else { "goal".to_owned() };
            out.push(
                Diagnostic::warning(
                    span.clone(),
                    format!(
                        "drone \"{}\"'s {what} is {:.3} m from drone \"{}\"'s start, within min_separation {} m: if \"{}\" does not take off, its pad blocks the goal",
                        a.name,
                        (goal - b.start).norm(),
                        b.name,
                        safety.min_separation,
                        b.name
                    ),
                )
                .help(format!(
                    "should \"{}\" be refused on its pad, \"{}\" lands short after stall_after_s = {} s; a goal at least {} m from every other start avoids it",
                    b.name, a.name, safety.stall_after_s, safety.min_separation
                )),
            );
        }
    }
}

/// Takeoff heights at or above the geofence's top.
fn heights(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let (arena, fence) = (&fleet.arena, Geofence::of(fleet));
    let top = fence.top_m();
    // Drones that inherit one height share its span: one error names them all.
    let mut too_high: Vec<(Range<usize>, Vec<&str>, f64)> = Vec::new();
    let mut by_span: HashMap<Range<usize>, usize> = HashMap::new();
    for (d, s) in fleet.drones.iter().zip(&spans.drones).filter(|(d, _)| d.enabled) {
        if d.takeoff_height >= top {
            match by_span.get(&s.takeoff_height) {
                Some(&k) => too_high[k].1.push(&d.name),
                None => {
                    by_span.insert(s.takeoff_height.clone(), too_high.len());
                    too_high.push((s.takeoff_height.clone(), vec![&d.name], d.takeoff_height));
                }
            }
        }
    }
    for (span, names, height) in too_high {
        out.push(
            Diagnostic::error(span, format!(
                "drone{} \"{}\" would fly at {height} m, at or above the geofence's top ({} m ceiling − {} m margin)",
                if names.len() == 1 { "" } else { "s" },
                names.join("\", \""),
                arena.ceiling,
                fence.margin_m()
            ))
            .help(format!("lower the height below {top} m or raise the arena's ceiling")),
        );
    }
}

/// Each enabled drone's start and goals: inside the geofence and at least r from every
/// obstacle's surface.
fn places(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let (fence, r) = (Geofence::of(fleet), fleet.planner.params.safety_radius);
    for (d, s) in fleet.drones.iter().zip(&spans.drones).filter(|(d, _)| d.enabled) {
        let many = d.legs.len() > 1;
        let goals = d.legs.iter().zip(&s.legs).enumerate().map(|(k, (g, span))| {
            (if many { format!("goal {}", k + 1) } else { "goal".to_owned() }, *g, span)
        });
        for (what, p, span) in std::iter::once(("start".to_owned(), d.start, &s.start)).chain(goals) {
            // A non-finite point is reported where it is built.
            if !(p.x.is_finite() && p.y.is_finite()) {
                continue;
            }
            for problem in place_problems(&fence, &fleet.arena.obstacles, r, p) {
                let diagnostic = match problem {
                    PlaceProblem::OutsideFence if !spans.arena_ok => continue,
                    PlaceProblem::OutsideFence => Diagnostic::error(span.clone(), format!(
                        "drone \"{}\"'s {what} [{}, {}] is outside the geofence (the arena shrunk by {} m)",
                        d.name, p.x, p.y, fence.margin_m()
                    ))
                    .help(format!(
                        "keep x in [{}, {}] and y in [{}, {}]",
                        fence.min().x,
                        fence.max().x,
                        fence.min().y,
                        fence.max().y
                    )),
                    PlaceProblem::NearObstacle { obstacle: k, distance: dist } => Diagnostic::error(span.clone(), format!(
                        "drone \"{}\"'s {what} is {} obstacle {} (surface distance {:.3} m < r = {r} m)",
                        d.name,
                        if dist < 0.0 { "inside" } else { "too close to" },
                        k + 1,
                        dist
                    ))
                    .help(format!("move the {what} at least r = {r} m clear of the obstacle ([[arena.obstacles]] number {})", k + 1)),
                };
                out.push(diagnostic);
            }
        }
    }
}

/// Why a point is no place for a drone to start or end: `rpf check` applies this rule to
/// every start and goal, and the flight to every goal the operator sends
/// (`rpf_station::Flight::command`), so that a live goal is as sound as one in the file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaceProblem {
    /// Outside the arena shrunk by the geofence margin.
    OutsideFence,
    /// Closer than r to obstacle `obstacle` (0-based) or inside it: `distance` to its
    /// surface, m, negative inside.
    NearObstacle {
        /// The obstacle's index in `[arena] obstacles`.
        obstacle: usize,
        /// From the point to its surface, m; negative inside.
        distance: f64,
    },
}

/// Every [`PlaceProblem`] of `p` with geofence `fence`, `obstacles` and safety radius `r`:
/// the geofence first, then each obstacle in order. A non-finite point is outside.
pub(crate) fn place_problems<'a>(
    fence: &Geofence,
    obstacles: &'a [rpf_planner::Obstacle],
    r: f64,
    p: Vec2,
) -> impl Iterator<Item = PlaceProblem> + 'a {
    let fence = (!fence.contains_xy(p)).then_some(PlaceProblem::OutsideFence);
    let obstacles = obstacles.iter().enumerate().filter_map(move |(obstacle, o)| {
        let distance = o.surface(&p).distance;
        (distance < r).then_some(PlaceProblem::NearObstacle { obstacle, distance })
    });
    fence.into_iter().chain(obstacles)
}

/// The first [`PlaceProblem`] of `p` with geofence `fence`, `obstacles` and safety radius `r`,
/// if any: the geofence first, then each obstacle in order. A non-finite point is outside.
pub fn place_problem(
    fence: &Geofence,
    obstacles: &[rpf_planner::Obstacle],
    r: f64,
    p: Vec2,
) -> Option<PlaceProblem> {
    place_problems(fence, obstacles, r, p).next()
}

/// The enabled drones at least `min_separation` apart wherever they stand together.
fn separations(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let safety = &fleet.safety;
    let enabled: Vec<_> = fleet.drones.iter().zip(&spans.drones).filter(|(d, _)| d.enabled).collect();
    // Where the drones stand together: on their starts; at each leg when they go on
    // together (a drone with fewer legs waits at its last); at their last goals, where they
    // all end. Independent drones pass their middle legs at times of their own.
    let most = enabled.iter().map(|(d, _)| d.legs.len()).max().unwrap_or(1);
    let together = fleet.planner.legs == crate::fleet::LegMode::Together;
    let mut moments: Vec<Option<usize>> = vec![None];
    moments.extend((0..most).filter(|k| together || *k + 1 == most).map(Some));
    if !together && enabled.iter().any(|(d, _)| d.legs.len() != most) {
        moments.push(Some(usize::MAX));
    }
    for moment in moments {
        let at = |d: &crate::fleet::Drone| match moment {
            None => d.start,
            Some(k) => d.legs.get(k.min(d.legs.len().saturating_sub(1))).copied().unwrap_or(d.start),
        };
        let what = |d: &crate::fleet::Drone| match moment {
            None => "start".to_owned(),
            Some(_) if d.legs.len() == 1 => "goal".to_owned(),
            Some(k) => format!("goal {}", k.min(d.legs.len().saturating_sub(1)) + 1),
        };
        let span = |d: &crate::fleet::Drone, s: &crate::build::DroneSpans| match moment {
            None => s.start.clone(),
            Some(k) => {
                s.legs.get(k.min(d.legs.len().saturating_sub(1))).cloned().unwrap_or_else(|| s.goal.clone())
            }
        };
        let mut grid = Grid::new(safety.min_separation);
        for (i, (a, sa)) in enabled.iter().enumerate() {
            let p = at(a);
            // Each drone once, against the first drone before it that is too close.
            if let Some(j) = grid.first_within(p, |j| at(enabled[j].0)) {
                let b = enabled[j].0;
                let gap = (p - at(b)).norm();
                let (wa, wb) = (what(a), what(b));
                out.push(
                    Diagnostic::error(
                        span(a, sa),
                        format!(
                            "drone \"{}\"'s {wa} is {gap:.3} m from drone \"{}\"'s {wb}, below the minimum separation {} m",
                            a.name, b.name, safety.min_separation
                        ),
                    )
                    .help(format!("move them at least {} m apart", safety.min_separation)),
                );
            }
            grid.insert(p, i);
        }
    }
}

/// Points in square cells as wide as the distance looked for, so that the points within it
/// of a point lie in its cell and the eight around it: finding them costs the points there,
/// not all of them, and a check over n drones stays linear unless they are stacked up.
struct Grid {
    cell: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl Grid {
    fn new(cell: f64) -> Self {
        Grid { cell, cells: HashMap::new() }
    }

    fn key(&self, p: Vec2) -> (i64, i64) {
        // Saturating casts: far points share the edge cells, and the distance decides.
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64)
    }

    fn insert(&mut self, p: Vec2, index: usize) {
        if p.x.is_finite() && p.y.is_finite() && self.cell > 0.0 {
            self.cells.entry(self.key(p)).or_default().push(index);
        }
    }

    /// The lowest index inserted whose point (`at(index)`) lies closer than the cell's width
    /// to `p`.
    fn first_within(&self, p: Vec2, at: impl Fn(usize) -> Vec2) -> Option<usize> {
        self.first_within_but(p, at, usize::MAX)
    }

    /// As [`Grid::first_within`], leaving out index `but`.
    fn first_within_but(&self, p: Vec2, at: impl Fn(usize) -> Vec2, but: usize) -> Option<usize> {
        if !(p.x.is_finite() && p.y.is_finite() && self.cell > 0.0) {
            return None;
        }
        let (cx, cy) = self.key(p);
        let mut first: Option<usize> = None;
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                let Some(list) = self.cells.get(&(cx.saturating_add(dx), cy.saturating_add(dy))) else {
                    continue;
                };
                // Each list is in insertion order: its first hit is its lowest.
                if let Some(&j) = list.iter().find(|&&j| j != but && (at(j) - p).norm() < self.cell) {
                    first = Some(first.map_or(j, |f| f.min(j)));
                }
            }
        }
        first
    }
}

/// The highest drone's takeoff and landing fit their timeouts: the mission takes off at
/// [`TAKEOFF_SPEED`] and lands at [`LAND_SPEED`], and the firmware reports a landing down within
/// [`LAND_CONFIRM_S`] of its duration. Each report points at the timeout when the file sets it, else at the height.
fn climbs(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    let safety = &fleet.safety;
    let highest = fleet
        .drones
        .iter()
        .zip(&spans.drones)
        .filter(|(d, _)| d.enabled)
        .max_by(|(a, _), (b, _)| a.takeoff_height.total_cmp(&b.takeoff_height));
    let Some((d, s)) = highest else { return };
    let h = d.takeoff_height;
    let (up, down) = (h / TAKEOFF_SPEED, h / LAND_SPEED);
    let at = |timeout: &Option<Range<usize>>| timeout.clone().unwrap_or(s.takeoff_height.clone());
    if up >= safety.takeoff_timeout_s {
        out.push(
            Diagnostic::error(
                at(&spans.takeoff_timeout),
                format!(
                    "drone \"{}\" needs {up:.1} s to climb to {h} m at {TAKEOFF_SPEED} m/s, not less than takeoff_timeout_s = {} s",
                    d.name, safety.takeoff_timeout_s
                ),
            )
            .help(format!("raise takeoff_timeout_s above {up:.1} s, or lower the takeoff height")),
        );
    }
    if down + LAND_CONFIRM_S > safety.land_timeout_s {
        out.push(
            Diagnostic::error(
                at(&spans.land_timeout),
                format!(
                    "drone \"{}\" needs {down:.1} s to land from {h} m at {LAND_SPEED} m/s, and {LAND_CONFIRM_S} s more for the firmware to report it down: more than land_timeout_s = {} s",
                    d.name, safety.land_timeout_s
                ),
            )
            .help(format!("raise land_timeout_s to {:.1} s or more, or lower the takeoff height", down + LAND_CONFIRM_S)),
        );
    }
}

fn radio_budget(fleet: &Fleet, spans: &Spans, out: &mut Vec<Diagnostic>) {
    for (i, s) in spans.radios.iter().enumerate() {
        let load = budget::load(fleet, i);
        if load.total() > load.budget {
            out.push(
                Diagnostic::error(s.table.clone(), over_budget_message(fleet, i, &load))
                    .help(over_budget_help(fleet, i, &load)),
            );
        }
    }
}

fn over_budget_message(fleet: &Fleet, i: usize, l: &RadioLoad) -> String {
    let r = &fleet.radios[i];
    format!(
        "dongle {} (channel {}) needs {:.0} packets/s for {} drones, over its budget of {:.0}: poses {:.0} + setpoints {:.0} + logs {:.0}",
        r.dongle,
        r.channel,
        l.total(),
        l.drones,
        l.budget,
        l.poses,
        l.setpoints,
        l.logs
    )
}

fn over_budget_help(fleet: &Fleet, i: usize, l: &RadioLoad) -> String {
    let r = &fleet.radios[i];
    let fits = budget::drones_that_fit(fleet, i);
    let mut ways = vec![format!(
        "move {} drones to another [[radio]] (this one fits {fits})",
        l.drones.saturating_sub(fits)
    )];
    if fleet.mocap.onboard() {
        ways.push(format!("lower [mocap] rate_hz, the pose log's (now {} Hz)", fleet.mocap.rate_hz));
    } else if !r.pose_broadcast {
        ways.push("set pose_broadcast = true".into());
    } else if r.pose_orientation {
        ways.push("set pose_orientation = false (4 positions per packet instead of 2 poses)".into());
    }
    if !fleet.mocap.onboard() {
        ways.push(format!("lower pose_rate_hz (now {} Hz)", r.pose_rate_hz));
    }
    format!("{} (docs/fleet.md, radio budget)", ways.join(", or "))
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod default_fleet {
    /// The repository's fleet.toml, the default of every command, passes every check.
    #[test]
    fn the_repository_fleet_is_valid() {
        let c = crate::check_str(include_str!("../../fleet.toml"), "fleet.toml");
        assert!(!c.diagnostics.has_errors(), "{}", c.diagnostics);
        let f = c.fleet.unwrap();
        assert_eq!((f.enabled().count(), f.radios.len()), (6, 2));
        for i in 0..f.radios.len() {
            let l = crate::budget::load(&f, i);
            assert!(l.total() < 0.2 * l.budget, "radio {i}: {l:?}");
        }
    }
}
