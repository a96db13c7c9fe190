//! From the file as written to a [`Fleet`]: defaults filled in, every value range-checked
//! where it stands. A bad value is reported and replaced by its default, so the cross checks
//! of [`crate::checks`] still run and the user sees every error at once; what could not be
//! built at all (a URI that does not parse) is marked so those checks skip it.

use std::net::{IpAddr, Ipv4Addr};
use std::ops::Range;
use std::path::PathBuf;
use std::str::FromStr;

use rpf_planner::{MethodName, Obstacle, Params, Vec2};
use toml::Spanned;

use crate::diagnostic::Diagnostic;
use crate::fleet::{Arena, Drone, Fleet, Mocap, Planner, Radio, Safety, defaults as d};
use crate::schema::{ObstacleSpec, RawFleet, RigidBody, Transmission, UpAxis};
use crate::uri::{Datarate, MAX_CHANNEL, RadioUri};

/// The spans the cross checks point at, parallel to the fleet's lists.
#[derive(Debug, Default)]
pub(crate) struct Spans {
    pub radios: Vec<RadioSpans>,
    pub drones: Vec<DroneSpans>,
    pub obstacles: Vec<Range<usize>>,
    /// Whether the arena's bounds are usable for geometry checks.
    pub arena_ok: bool,
    pub ceiling: Range<usize>,
    pub geofence_margin: Range<usize>,
    pub min_separation: Range<usize>,
}

#[derive(Debug, Default)]
pub(crate) struct RadioSpans {
    pub table: Range<usize>,
    pub dongle: Range<usize>,
    pub channel: Range<usize>,
}

#[derive(Debug, Default)]
pub(crate) struct DroneSpans {
    pub name: Range<usize>,
    pub uri: Range<usize>,
    pub rigid_body: Range<usize>,
    pub start: Range<usize>,
    pub goal: Range<usize>,
    pub takeoff_height: Range<usize>,
    /// The URI parsed and names a `[[radio]]`; `Drone::radio` and `Drone::uri` are real.
    pub radio_ok: bool,
}

/// The highest channel whose 2 MHz-wide signal (±1 MHz) stays inside the 2400–2483.5 MHz band.
pub(crate) const MAX_BAND_CHANNEL: u8 = 82;

/// A number with where it came from.
#[derive(Clone, Debug)]
struct Num {
    value: f64,
    span: Range<usize>,
}

fn num(v: &Option<Spanned<f64>>, default: f64, fallback: &Range<usize>) -> Num {
    match v {
        Some(s) => Num { value: *s.get_ref(), span: s.span() },
        None => Num { value: default, span: fallback.clone() },
    }
}

/// Checks a number against `ok`; on failure reports `what` and returns `default`.
fn checked(
    out: &mut Vec<Diagnostic>,
    n: Num,
    default: f64,
    ok: impl Fn(f64) -> bool,
    what: impl FnOnce(f64) -> (String, String),
) -> f64 {
    if n.value.is_finite() && ok(n.value) {
        n.value
    } else {
        let (message, help) = what(n.value);
        out.push(Diagnostic::error(n.span, message).help(help));
        default
    }
}

fn positive(out: &mut Vec<Diagnostic>, key: &str, n: Num, default: f64, unit: &str) -> f64 {
    checked(
        out,
        n,
        default,
        |v| v > 0.0,
        |v| {
            (format!("`{key}` must be a positive number of {unit}, is {v}"), format!("set {key} = {default}"))
        },
    )
}

fn non_negative(out: &mut Vec<Diagnostic>, key: &str, n: Num, default: f64) -> f64 {
    checked(
        out,
        n,
        default,
        |v| v >= 0.0,
        |v| (format!("`{key}` must be zero or positive, is {v}"), format!("set {key} = {default}")),
    )
}

fn span_of<T>(v: &Option<Spanned<T>>, fallback: &Range<usize>) -> Range<usize> {
    v.as_ref().map_or(fallback.clone(), Spanned::span)
}

fn missing(end: usize, section: &str, example: &str) -> Diagnostic {
    Diagnostic::error(end..end, format!("the fleet file has no {section}"))
        .help(format!("add it, e.g. {example} (docs/fleet.md)"))
}

/// Builds the fleet; `None` only if a required section is missing.
pub(crate) fn build(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> Option<(Fleet, Spans)> {
    let end = raw.end;
    let mut absent = raw.failed("mocap") || raw.failed("arena");
    if raw.mocap.is_none() && !raw.failed("mocap") {
        out.push(missing(end, "[mocap] section", "[mocap] server = \"192.168.1.10\""));
        absent = true;
    }
    if raw.arena.is_none() && !raw.failed("arena") {
        out.push(missing(
            end,
            "[arena] section",
            "[arena] min = [-2.0, -2.0] max = [2.0, 2.0] ceiling = 2.0",
        ));
        absent = true;
    }
    if raw.radios.is_empty() && !raw.failed("radio") {
        out.push(missing(end, "[[radio]]", "[[radio]] dongle = 0 channel = 80"));
        absent = true;
    }
    if raw.drones.is_empty() && !raw.failed("drone") {
        out.push(missing(
            end,
            "[[drone]]",
            "[[drone]] name = \"cf1\" uri = \"radio://0/80/2M/E7E7E7E701\" start = [0.0, 0.0] goal = [1.0, 0.0]",
        ));
        absent = true;
    }
    let (Some(mocap), Some(arena)) = (&raw.mocap, &raw.arena) else { return None };
    if absent {
        return None;
    }
    let mut spans = Spans::default();
    let mocap = build_mocap(mocap, out);
    let arena = build_arena(arena, &mut spans, out);
    let planner = build_planner(raw, out);
    let safety = build_safety(raw, &planner.params, &arena, &mut spans, out);
    let radios = raw.radios.iter().map(|r| build_radio(r, &mocap, &mut spans, out)).collect::<Vec<_>>();
    let drones = raw.drones.iter().map(|dr| build_drone(raw, dr, &arena, &radios, &mut spans, out)).collect();
    Some((Fleet { mocap, radios, arena, planner, safety, drones }, spans))
}

fn ip(out: &mut Vec<Diagnostic>, key: &str, v: &Spanned<String>, example: &str) -> Option<IpAddr> {
    match IpAddr::from_str(v.get_ref()) {
        Ok(a) => Some(a),
        Err(_) => {
            out.push(
                Diagnostic::error(v.span(), format!("`{key}` must be an IP address, is \"{}\"", v.get_ref()))
                    .help(format!("write the address in digits, e.g. {key} = \"{example}\"")),
            );
            None
        }
    }
}

fn build_mocap(m: &Spanned<crate::schema::MocapSpec>, out: &mut Vec<Diagnostic>) -> Mocap {
    let table = m.span();
    let m = m.get_ref();
    let any = IpAddr::V4(Ipv4Addr::UNSPECIFIED);
    let server = ip(out, "server", &m.server, "192.168.1.10").unwrap_or(any);
    let local_interface =
        m.local_interface.as_ref().and_then(|v| ip(out, "local_interface", v, "192.168.1.20"));
    let group_default = Ipv4Addr::from(d::MULTICAST_GROUP);
    let multicast_group = match &m.multicast_group {
        None => group_default,
        Some(g) => match Ipv4Addr::from_str(g.get_ref()) {
            Ok(a) if a.is_multicast() => a,
            _ => {
                out.push(
                    Diagnostic::error(
                        g.span(),
                        format!("`multicast_group` \"{}\" is not an IPv4 multicast address", g.get_ref()),
                    )
                    .help(format!("use Motive's group, by default multicast_group = \"{group_default}\"")),
                );
                group_default
            }
        },
    };
    let command_port = m.command_port.as_ref().map_or(d::COMMAND_PORT, |p| *p.get_ref());
    let data_port = m.data_port.as_ref().map_or(d::DATA_PORT, |p| *p.get_ref());
    if command_port == data_port || command_port == 0 || data_port == 0 {
        out.push(
            Diagnostic::error(
                span_of(&m.data_port, &span_of(&m.command_port, &table)),
                "`command_port` and `data_port` must be two different non-zero ports",
            )
            .help(format!(
                "Motive's defaults are command_port = {} and data_port = {}",
                d::COMMAND_PORT,
                d::DATA_PORT
            )),
        );
    }
    let rate = num(&m.rate_hz, d::MOCAP_RATE_HZ, &table);
    let rate_hz = checked(
        out,
        rate,
        d::MOCAP_RATE_HZ,
        |v| v > 0.0 && v <= 1000.0,
        |v| {
            (
                format!("`rate_hz` must lie in (0, 1000] Hz, is {v}"),
                "set it to Motive's camera frame rate, e.g. rate_hz = 120".into(),
            )
        },
    );
    Mocap {
        server,
        local_interface: local_interface.unwrap_or(any),
        transmission: m.transmission.as_ref().map_or(Transmission::Multicast, |t| *t.get_ref()),
        multicast_group,
        command_port,
        data_port,
        up_axis: m.up_axis.as_ref().map_or(UpAxis::Z, |u| *u.get_ref()),
        rate_hz,
    }
}

fn build_radio(
    r: &Spanned<crate::schema::RadioSpec>,
    mocap: &Mocap,
    spans: &mut Spans,
    out: &mut Vec<Diagnostic>,
) -> Radio {
    let table = r.span();
    let r = r.get_ref();
    let channel = *r.channel.get_ref();
    if channel > MAX_CHANNEL {
        out.push(
            Diagnostic::error(r.channel.span(), format!("channel {channel} is above {MAX_CHANNEL}")).help(
                "pick a channel from 0 to 100 (the Crazyradio 2.0 stops at 100, crazyflie-link at 125)",
            ),
        );
    } else if channel > 100 {
        out.push(
            Diagnostic::warning(r.channel.span(), format!("channel {channel} is above 100, which a Crazyradio 2.0 cannot use, and outside the 2.4 GHz band"))
                .help(format!("pick a channel from 0 to {MAX_BAND_CHANNEL} (2400–2483.5 MHz)")),
        );
    } else if channel > MAX_BAND_CHANNEL {
        out.push(
            Diagnostic::warning(r.channel.span(), format!("channel {channel} ({} MHz) is outside the 2400–2483.5 MHz band", 2400 + u32::from(channel)))
                .help(format!("pick a channel from 0 to {MAX_BAND_CHANNEL}: ETSI EN 300 328 (EU) and FCC §15.247 (US) end the band at 2483.5 MHz")),
        );
    }
    let datarate = match &r.datarate {
        None => Datarate::M2,
        Some(s) => match s.get_ref().parse::<Datarate>() {
            Ok(Datarate::M2) => Datarate::M2,
            Ok(other) => {
                out.push(
                    Diagnostic::error(s.span(), format!("datarate {other} cannot be used: crazyflie-link talks 2M only (it ignores the URI's datarate)"))
                        .help("set datarate = \"2M\" here, in the drones' URIs and in the drones' radio settings"),
                );
                Datarate::M2
            }
            Err(e) => {
                out.push(Diagnostic::error(s.span(), e.to_string()).help("set datarate = \"2M\""));
                Datarate::M2
            }
        },
    };
    let pose_rate = num(&r.pose_rate_hz, mocap.rate_hz, &table);
    let pose_rate_hz = checked(
        out,
        pose_rate,
        mocap.rate_hz,
        |v| v > 0.0 && v <= mocap.rate_hz,
        |v| {
            (
                format!("`pose_rate_hz` must lie in (0, {}] Hz (the mocap rate), is {v}", mocap.rate_hz),
                "forward poses at most as often as Motive sends them; 50 to 100 Hz is plenty".into(),
            )
        },
    );
    let budget = positive(
        out,
        "budget",
        num(&r.budget, d::RADIO_BUDGET, &table),
        d::RADIO_BUDGET,
        "packets per second",
    );
    spans.radios.push(RadioSpans { table, dongle: r.dongle.span(), channel: r.channel.span() });
    Radio {
        dongle: *r.dongle.get_ref(),
        channel,
        datarate,
        pose_broadcast: r.pose_broadcast.as_ref().is_none_or(|b| *b.get_ref()),
        pose_orientation: r.pose_orientation.as_ref().is_some_and(|b| *b.get_ref()),
        pose_rate_hz,
        budget,
    }
}

fn build_arena(a: &Spanned<crate::schema::ArenaSpec>, spans: &mut Spans, out: &mut Vec<Diagnostic>) -> Arena {
    let table = a.span();
    let a = a.get_ref();
    let (min, max) = (*a.min.get_ref(), *a.max.get_ref());
    spans.arena_ok = min.iter().chain(&max).all(|v| v.is_finite()) && min[0] < max[0] && min[1] < max[1];
    if !spans.arena_ok {
        out.push(
            Diagnostic::error(
                a.max.span(),
                format!("arena `max` {max:?} must lie above and right of `min` {min:?}"),
            )
            .help("give min = [x, y] the lower-left corner and max = [x, y] the upper-right one, in metres"),
        );
    }
    spans.ceiling = a.ceiling.span();
    let ceiling = positive(out, "ceiling", num(&Some(a.ceiling.clone()), 2.0, &table), 2.0, "metres");
    let flight_altitude = positive(
        out,
        "flight_altitude",
        num(&a.flight_altitude, d::FLIGHT_ALTITUDE, &table),
        d::FLIGHT_ALTITUDE,
        "metres",
    );
    let mut obstacles = Vec::new();
    for o in &a.obstacles {
        spans.obstacles.push(o.span());
        let bad = |what: &str| {
            Diagnostic::error(o.span(), format!("obstacle: {what}"))
                .help("centres are [x, y] in metres; radius and both sizes must be positive")
        };
        match o.get_ref() {
            ObstacleSpec::Circle { center, radius } => {
                if !(center.iter().all(|v| v.is_finite()) && radius.is_finite() && *radius > 0.0) {
                    out.push(bad(&format!("circle at {center:?} with radius {radius} is not a circle")));
                }
                obstacles.push(Obstacle::Circle { center: v2(*center), radius: *radius });
            }
            ObstacleSpec::Rect { center, size, yaw_deg } => {
                if !(center.iter().chain(size).all(|v| v.is_finite())
                    && size.iter().all(|s| *s > 0.0)
                    && yaw_deg.is_finite())
                {
                    out.push(bad(&format!("rect at {center:?} of size {size:?} is not a rectangle")));
                }
                obstacles.push(Obstacle::Rect {
                    center: v2(*center),
                    half_extents: v2(*size) / 2.0,
                    yaw: yaw_deg.to_radians(),
                });
            }
        }
    }
    Arena {
        min: v2(min),
        max: v2(max),
        ceiling,
        flight_altitude,
        border_is_obstacle: a.border_is_obstacle.as_ref().is_some_and(|b| *b.get_ref()),
        obstacles,
    }
}

fn v2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

fn build_planner(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> Planner {
    let empty = crate::schema::PlannerSpec::default();
    let (p, table) = raw.planner.as_ref().map_or((&empty, raw.end..raw.end), |p| (p.get_ref(), p.span()));
    let method = match &p.method {
        None => MethodName::Rpf,
        Some(m) => MethodName::from_str(m.get_ref()).unwrap_or_else(|e| {
            out.push(
                Diagnostic::error(m.span(), e)
                    .help("set method = \"rpf\" (or \"apf\" to fly without a policy)"),
            );
            MethodName::Rpf
        }),
    };
    let dp = Params::default();
    let pos = |out: &mut Vec<Diagnostic>, key: &str, v: &Option<Spanned<f64>>, def: f64, unit: &str| {
        positive(out, key, num(v, def, &table), def, unit)
    };
    let rate = num(&p.rate_hz, d::PLANNER_RATE_HZ, &table);
    let rate_hz = checked(
        out,
        rate,
        d::PLANNER_RATE_HZ,
        |v| v > 0.0 && v <= 100.0,
        |v| {
            (
                format!("`rate_hz` must lie in (0, 100] Hz, is {v}"),
                format!("set rate_hz = {}", d::PLANNER_RATE_HZ),
            )
        },
    );
    let params = Params {
        speed: pos(out, "speed", &p.speed, dp.speed, "m/s"),
        safety_radius: pos(out, "safety_radius", &p.safety_radius, dp.safety_radius, "metres"),
        detection_range: pos(out, "detection_range", &p.detection_range, dp.detection_range, "metres"),
        influence_range: pos(out, "influence_range", &p.influence_range, dp.influence_range, "metres"),
        wall_threshold: non_negative(
            out,
            "wall_threshold",
            num(&p.wall_threshold, dp.wall_threshold, &table),
            dp.wall_threshold,
        ),
        goal_range: pos(out, "goal_range", &p.goal_range, dp.goal_range, "metres"),
    };
    let eta = non_negative(out, "eta", num(&p.eta, d::APF_GAINS.0, &table), d::APF_GAINS.0);
    let lambda = non_negative(out, "lambda", num(&p.lambda, d::APF_GAINS.1, &table), d::APF_GAINS.1);
    let policy = PathBuf::from(p.policy.as_ref().map_or(d::POLICY, |s| s.get_ref().as_str()));
    Planner { method, policy, rate_hz, params, apf_gains: (eta, lambda) }
}

fn build_safety(
    raw: &RawFleet,
    params: &Params,
    arena: &Arena,
    spans: &mut Spans,
    out: &mut Vec<Diagnostic>,
) -> Safety {
    let empty = crate::schema::SafetySpec::default();
    let (s, table) = raw.safety.as_ref().map_or((&empty, raw.end..raw.end), |s| (s.get_ref(), s.span()));
    let secs = |out: &mut Vec<Diagnostic>, key: &str, v: &Option<Spanned<f64>>, def: f64| {
        positive(out, key, num(v, def, &table), def, "seconds")
    };
    let pose_stale_s = secs(out, "pose_stale_s", &s.pose_stale_s, d::POSE_STALE_S);
    let lost = num(&s.pose_lost_s, d::POSE_LOST_S.max(pose_stale_s), &table);
    let pose_lost_s = checked(
        out,
        lost,
        d::POSE_LOST_S.max(pose_stale_s),
        |v| v > pose_stale_s,
        |v| {
            (
                format!("`pose_lost_s` ({v} s) must be longer than `pose_stale_s` ({pose_stale_s} s)"),
                "a drone first holds on a stale pose, then lands when it is lost; set pose_lost_s = 1.0"
                    .into(),
            )
        },
    );
    let volts = |out: &mut Vec<Diagnostic>, key: &str, v: &Option<Spanned<f64>>, def: f64| {
        checked(
            out,
            num(v, def, &table),
            def,
            |v| (3.0..=4.3).contains(&v),
            |v| {
                (
                    format!("`{key}` must be a one-cell LiPo voltage from 3.0 to 4.3 V, is {v}"),
                    format!("set {key} = {def} (volts, not millivolts)"),
                )
            },
        )
    };
    let battery_warn_v = volts(out, "battery_warn_v", &s.battery_warn_v, d::BATTERY_WARN_V);
    let crit = num(&s.battery_critical_v, d::BATTERY_CRITICAL_V, &table);
    let crit_span = crit.span.clone();
    let battery_critical_v = volts(out, "battery_critical_v", &s.battery_critical_v, d::BATTERY_CRITICAL_V);
    if battery_critical_v >= battery_warn_v {
        out.push(
            Diagnostic::error(crit_span, format!("`battery_critical_v` ({battery_critical_v} V) must be below `battery_warn_v` ({battery_warn_v} V)"))
                .help("the warning comes first, then the landing; e.g. battery_warn_v = 3.8 and battery_critical_v = 3.7"),
        );
    }
    spans.geofence_margin = span_of(&s.geofence_margin, &table);
    let half_side = ((arena.max - arena.min) / 2.0).min();
    let margin = num(&s.geofence_margin, d::GEOFENCE_MARGIN.min(half_side / 2.0).max(0.0), &table);
    let geofence_margin = checked(
        out,
        margin,
        0.0,
        |v| v >= 0.0 && (!spans.arena_ok || v < half_side),
        |v| {
            (
                format!(
                    "`geofence_margin` must be at least 0 and less than half the arena's narrower side ({half_side} m), is {v}"
                ),
                format!("set geofence_margin = {}", d::GEOFENCE_MARGIN),
            )
        },
    );
    spans.min_separation = span_of(&s.min_separation, &table);
    let two_r = 2.0 * params.safety_radius;
    let min_separation = checked(
        out,
        num(&s.min_separation, two_r, &table),
        two_r,
        |v| v >= two_r - 1e-12,
        |v| {
            (
                format!("`min_separation` ({v} m) is below 2r = {two_r} m, where two drones already collide"),
                format!("leave it out (it defaults to 2r) or set min_separation = {two_r} or more"),
            )
        },
    );
    Safety {
        pose_stale_s,
        pose_lost_s,
        link_lost_s: secs(out, "link_lost_s", &s.link_lost_s, d::LINK_LOST_S),
        battery_warn_v,
        battery_critical_v,
        geofence_margin,
        min_separation,
        connect_timeout_s: secs(out, "connect_timeout_s", &s.connect_timeout_s, d::CONNECT_TIMEOUT_S),
        takeoff_timeout_s: secs(out, "takeoff_timeout_s", &s.takeoff_timeout_s, d::TAKEOFF_TIMEOUT_S),
        land_timeout_s: secs(out, "land_timeout_s", &s.land_timeout_s, d::LAND_TIMEOUT_S),
    }
}

fn build_drone(
    raw: &RawFleet,
    dr: &Spanned<crate::schema::DroneSpec>,
    arena: &Arena,
    radios: &[Radio],
    spans: &mut Spans,
    out: &mut Vec<Diagnostic>,
) -> Drone {
    let table = dr.span();
    let dr = dr.get_ref();
    let empty = crate::schema::DefaultsSpec::default();
    let (df, df_table) = raw.defaults.as_ref().map_or((&empty, table.clone()), |x| (x.get_ref(), x.span()));
    // The drone's own key wins, then [defaults], then the built-in default.
    let pick =
        |own: &Option<Spanned<f64>>, shared: &Option<Spanned<f64>>, def: f64, def_span: &Range<usize>| {
            if own.is_some() {
                num(own, def, &table)
            } else {
                num(shared, def, if shared.is_some() { &df_table } else { def_span })
            }
        };
    let name = dr.name.get_ref().clone();
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        out.push(
            Diagnostic::error(
                dr.name.span(),
                format!("drone name \"{name}\" must be letters, digits, `_` or `-`"),
            )
            .help("the name appears in commands such as `--occlude NAME:T0-T1`; e.g. name = \"cf1\""),
        );
    }
    let (uri, radio) = match dr.uri.get_ref().parse::<RadioUri>() {
        Err(e) => {
            out.push(
                Diagnostic::error(dr.uri.span(), format!("bad URI: {e}"))
                    .help("e.g. uri = \"radio://0/80/2M/E7E7E7E701\""),
            );
            (None, None)
        }
        Ok(u) => {
            // With a [[radio]] that did not parse, "no such radio" would only mislead; and a
            // disabled spare may name a radio that is not plugged in today.
            let enabled = dr.enabled.as_ref().is_none_or(|b| *b.get_ref());
            let mut sink = Vec::new();
            let sink = if raw.failed("radio") || !enabled { &mut sink } else { &mut *out };
            let radio = find_radio(&u, radios, dr.uri.span(), sink);
            (Some(u), radio)
        }
    };
    let takeoff = pick(&dr.takeoff_height, &df.takeoff_height, arena.flight_altitude, &table);
    let takeoff_span = takeoff.span.clone();
    let takeoff_height = positive(out, "takeoff_height", takeoff, arena.flight_altitude, "metres");
    let tol = pick(&dr.start_tolerance, &df.start_tolerance, d::START_TOLERANCE, &table);
    let start_tolerance = positive(out, "start_tolerance", tol, d::START_TOLERANCE, "metres");
    let log = pick(&dr.log_rate_hz, &df.log_rate_hz, d::LOG_RATE_HZ, &table);
    let log_rate_hz = non_negative(out, "log_rate_hz", log, d::LOG_RATE_HZ);
    let status = pick(&dr.status_rate_hz, &df.status_rate_hz, d::STATUS_RATE_HZ, &table);
    let status_rate_hz =
        positive(out, "status_rate_hz", status, d::STATUS_RATE_HZ, "Hz (the battery is read from it)");
    for (key, v) in [("start", &dr.start), ("goal", &dr.goal)] {
        if !v.get_ref().iter().all(|x| x.is_finite()) {
            out.push(
                Diagnostic::error(v.span(), format!("`{key}` must be finite, is {:?}", v.get_ref()))
                    .help("give [x, y] in metres"),
            );
        }
    }
    let rigid_body = match &dr.rigid_body {
        None => RigidBody::Name(name.clone()),
        Some(rb) => {
            match rb.get_ref() {
                RigidBody::Name(n) if n.is_empty() => {
                    out.push(Diagnostic::error(rb.span(), "`rigid_body` is empty").help(
                        "give the asset's name in Motive, or leave the key out to use the drone's name",
                    ))
                }
                RigidBody::Id(i) if *i < 0 => out.push(
                    Diagnostic::error(rb.span(), format!("rigid body id {i} is negative"))
                        .help("Motive's streaming ids are positive"),
                ),
                _ => {}
            }
            rb.get_ref().clone()
        }
    };
    spans.drones.push(DroneSpans {
        name: dr.name.span(),
        uri: dr.uri.span(),
        rigid_body: span_of(&dr.rigid_body, &dr.name.span()),
        start: dr.start.span(),
        goal: dr.goal.span(),
        takeoff_height: takeoff_span,
        radio_ok: radio.is_some(),
    });
    Drone {
        name,
        uri: uri.unwrap_or(RadioUri {
            dongle: 0,
            channel: 0,
            datarate: Datarate::M2,
            address: 0,
            query: None,
        }),
        rigid_body,
        start: v2(*dr.start.get_ref()),
        start_tolerance,
        goal: v2(*dr.goal.get_ref()),
        takeoff_height,
        enabled: dr.enabled.as_ref().is_none_or(|b| *b.get_ref()),
        log_rate_hz,
        status_rate_hz,
        radio: radio.unwrap_or(usize::MAX),
    }
}

/// The `[[radio]]` a URI goes through: same dongle and channel. A dongle stays on one channel,
/// because retuning costs about a millisecond per switch (crtp.md §11), a whole packet slot.
fn find_radio(
    u: &RadioUri,
    radios: &[Radio],
    span: Range<usize>,
    out: &mut Vec<Diagnostic>,
) -> Option<usize> {
    if let Some(i) = radios.iter().position(|r| r.dongle == u.dongle && r.channel == u.channel) {
        if radios[i].datarate != u.datarate {
            out.push(
                Diagnostic::error(
                    span,
                    format!(
                        "the URI's datarate {} differs from radio {}'s {}",
                        u.datarate, u.dongle, radios[i].datarate
                    ),
                )
                .help(format!("write {} in the URI", radios[i].datarate)),
            );
            return None;
        }
        return Some(i);
    }
    let help = match radios.iter().find(|r| r.dongle == u.dongle) {
        Some(r) => format!(
            "dongle {} is on channel {}: move the drone to channel {} (URI and drone config), or add a [[radio]] with another dongle on channel {}",
            r.dongle, r.channel, r.channel, u.channel
        ),
        None => format!(
            "add a [[radio]] with dongle = {} and channel = {}, or change the URI",
            u.dongle, u.channel
        ),
    };
    out.push(
        Diagnostic::error(span, format!("no [[radio]] has dongle {} on channel {}", u.dongle, u.channel))
            .help(help),
    );
    None
}

#[cfg(test)]
mod tests {
    use crate::fleet::defaults as d;
    use crate::testkit::{BASE, edit, errors, one_error};
    use crate::{Datarate, RigidBody, Transmission, UpAxis, check_str};

    #[test]
    fn defaults_fill_every_key_left_out() {
        let f = check_str(BASE, "t.toml").fleet.unwrap();
        assert_eq!(f.mocap.transmission, Transmission::Multicast);
        assert_eq!(f.mocap.up_axis, UpAxis::Z);
        assert_eq!((f.mocap.command_port, f.mocap.data_port), (1510, 1511));
        assert_eq!(f.mocap.multicast_group.octets(), d::MULTICAST_GROUP);
        let r = &f.radios[0];
        assert_eq!((r.datarate, r.pose_broadcast, r.pose_orientation), (Datarate::M2, true, false));
        assert_eq!((r.pose_rate_hz, r.budget), (d::MOCAP_RATE_HZ, d::RADIO_BUDGET));
        assert_eq!(f.planner.rate_hz, 10.0);
        assert_eq!(f.planner.policy.to_str(), Some(d::POLICY));
        assert_eq!(f.planner.apf_gains, d::APF_GAINS);
        assert_eq!(f.safety.min_separation, 2.0 * f.planner.params.safety_radius);
        let cf1 = &f.drones[0];
        assert_eq!(cf1.rigid_body, RigidBody::Name("cf1".into()));
        assert_eq!((cf1.takeoff_height, cf1.start_tolerance), (d::FLIGHT_ALTITUDE, d::START_TOLERANCE));
        assert!(cf1.enabled);
        assert_eq!((f.drones[1].radio, f.drones[2].radio), (0, 1));
    }

    #[test]
    fn a_drone_overrides_the_defaults_section() {
        let text = format!("{BASE}\n[defaults]\ntakeoff_height = 0.8\nlog_rate_hz = 5\n").replacen(
            "name = \"cf2\"",
            "name = \"cf2\"\ntakeoff_height = 1.2",
            1,
        );
        let f = check_str(&text, "t.toml").fleet.unwrap();
        let h: Vec<_> = f.drones.iter().map(|d| (d.takeoff_height, d.log_rate_hz)).collect();
        assert_eq!(h, [(0.8, 5.0), (1.2, 5.0), (0.8, 5.0)]);
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        let cases = [
            (edit("method = \"apf\"", "method = \"apf\"\nrate_hz = 0"), 20, "`rate_hz` must lie in (0, 100]"),
            (
                edit("method = \"apf\"", "method = \"apf\"\nspeed = -0.5"),
                20,
                "`speed` must be a positive number",
            ),
            (edit("method = \"apf\"", "method = \"astar\""), 19, "unknown method `astar`"),
            (edit("ceiling = 2.0", "ceiling = 0.0"), 15, "`ceiling` must be a positive number"),
            (edit("max = [2.0, 2.0]", "max = [-3.0, 2.0]"), 14, "must lie above and right of"),
            (edit("radius = 0.3", "radius = -0.3"), 16, "is not a circle"),
            (
                edit("server = \"192.168.1.10\"", "server = \"motive.lab\""),
                2,
                "`server` must be an IP address",
            ),
            (
                edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\nrate_hz = 5000"),
                3,
                "`rate_hz` must lie in (0, 1000]",
            ),
            (edit("channel = 76", "channel = 76\ndatarate = \"1M\""), 11, "crazyflie-link talks 2M only"),
            (
                edit("channel = 76", "channel = 76\npose_rate_hz = 200"),
                11,
                "`pose_rate_hz` must lie in (0, 120]",
            ),
            (edit("name = \"cf1\"", "name = \"cf 1\""), 22, "must be letters, digits"),
            (
                edit("name = \"cf1\"", "name = \"cf1\"\nstart_tolerance = 0"),
                23,
                "`start_tolerance` must be a positive",
            ),
            (edit("name = \"cf1\"", "name = \"cf1\"\nrigid_body = -4"), 23, "rigid body id -4 is negative"),
            (format!("{BASE}[safety]\nbattery_critical_v = 3700\n"), 39, "from 3.0 to 4.3 V, is 3700"),
            (format!("{BASE}[safety]\nbattery_warn_v = 3.6\n"), 38, "must be below `battery_warn_v`"),
            (
                format!("{BASE}[safety]\npose_stale_s = 0.5\npose_lost_s = 0.2\n"),
                40,
                "must be longer than `pose_stale_s`",
            ),
            (format!("{BASE}[safety]\nmin_separation = 0.1\n"), 39, "is below 2r = 0.2 m"),
            (format!("{BASE}[safety]\ngeofence_margin = 2.5\n"), 39, "`geofence_margin` must be at least 0"),
            (format!("{BASE}[mocap2]\n"), 38, "unknown section"),
        ];
        for (text, line, fragment) in cases {
            let (l, msg) = one_error(&text);
            assert!(msg.contains(fragment), "expected `{fragment}`, got `{msg}`");
            assert_eq!(l, line, "{msg}");
        }
    }

    #[test]
    fn channels_outside_the_band_warn() {
        let c = check_str(
            &edit("channel = 76", "channel = 90").replace("radio://1/76", "radio://1/90"),
            "t.toml",
        );
        assert!(c.fleet.is_some());
        let w = &c.diagnostics.items[0];
        assert_eq!(w.severity, crate::Severity::Warning);
        assert!(w.message.contains("channel 90 (2490 MHz) is outside the 2400–2483.5 MHz band"), "{w:?}");
        assert!(check_str(BASE, "t.toml").diagnostics.items.is_empty());
    }

    #[test]
    fn channels_above_125_are_refused() {
        let e = errors(&edit("channel = 76", "channel = 126"));
        assert!(e.contains(&(10, "channel 126 is above 125".to_owned())), "{e:#?}");
    }

    #[test]
    fn uris_must_parse_and_name_a_radio() {
        let (l, m) = one_error(&edit("E7E7E7E701", "E7E7E7E7E701"));
        assert!(l == 23 && m.contains("bad URI: address"), "{l} {m}");
        let (l, m) = one_error(&edit("radio://0/80/2M/E7E7E7E702", "radio://2/80/2M/E7E7E7E702"));
        assert!(l == 29 && m == "no [[radio]] has dongle 2 on channel 80", "{l} {m}");
        let c = check_str(&edit("radio://0/80/2M/E7E7E7E702", "radio://0/84/2M/E7E7E7E702"), "t.toml");
        let d = &c.diagnostics.items[0];
        assert!(d.help.as_deref().unwrap_or("").contains("dongle 0 is on channel 80"), "{d:?}");
        let (l, m) = one_error(&edit("radio://0/80/2M/E7E7E7E702", "radio://0/80/1M/E7E7E7E702"));
        assert!(l == 29 && m.contains("datarate 1M differs"), "{l} {m}");
    }

    #[test]
    fn missing_sections_are_named_together() {
        let text = "[planner]\nmethod = \"apf\"\n";
        let e = errors(text);
        let msgs: Vec<_> = e.iter().map(|(_, m)| m.as_str()).collect();
        assert_eq!(
            msgs,
            [
                "the fleet file has no [[drone]]",
                "the fleet file has no [[radio]]",
                "the fleet file has no [arena] section",
                "the fleet file has no [mocap] section",
            ]
        );
    }
}
