//! `[[drone]]` with `[defaults]`: names, URIs and the radio each goes through, rigid bodies,
//! starts, goals and per-drone rates.

use std::ops::Range;

use toml::Spanned;

use super::DroneSpans;
use super::arena::v2;
use super::{
    LOG_RATE_HZ, MAX_HEIGHT_M, MIN_TAKEOFF_HEIGHT_M, Max, Num, Spans, num, positive, span_of, within,
};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Arena, Drone, Radio, defaults as d};
use crate::schema::{RawFleet, RigidBody};
use crate::uri::{Datarate, DroneUri, RadioUri};

pub(super) fn drone(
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
    let pick = Pick { table: &table, df_table: &df_table };
    let name = dr.name.get_ref().clone();
    check_name(&name, dr, out);
    let (uri, radio, link_ok) = link(raw, dr, radios, out);
    let inherited = inherited(raw, dr, df, arena, pick, out);
    if !dr.start.get_ref().iter().all(|x| x.is_finite()) {
        out.push(
            Diagnostic::error(
                dr.start.span(),
                format!("`start` must be finite, is {:?}", dr.start.get_ref()),
            )
            .help("give [x, y] in metres"),
        );
    }
    let legs = super::legs::legs(dr, (df, &df_table), &table, out);
    let rigid_body = rigid_body(dr, &name, out);
    spans.drones.push(DroneSpans {
        name: dr.name.span(),
        uri: dr.uri.span(),
        rigid_body: span_of(&dr.rigid_body, &dr.name.span()),
        start: dr.start.span(),
        goal: super::legs::first_span(&legs),
        legs: legs.spans.clone(),
        takeoff_height: inherited.takeoff_span,
        link_ok,
    });
    Drone {
        name,
        uri: uri.unwrap_or(DroneUri::Radio(RadioUri {
            dongle: 0,
            channel: 0,
            datarate: Datarate::M2,
            address: 0,
            query: None,
        })),
        rigid_body,
        start: v2(*dr.start.get_ref()),
        start_tolerance: inherited.start_tolerance,
        legs: legs.goals,
        hold_s: legs.hold_s,
        repeat: legs.repeat,
        takeoff_height: inherited.takeoff_height,
        enabled: dr.enabled.as_ref().is_none_or(|b| *b.get_ref()),
        log_rate_hz: inherited.log_rate_hz,
        status_rate_hz: inherited.status_rate_hz,
        radio,
    }
}

/// Where a per-drone number comes from: the drone's own key wins, then `[defaults]`, then
/// the built-in default. The spans say which table an error points at.
#[derive(Clone, Copy)]
struct Pick<'a> {
    /// The drone's `[[drone]]` table.
    table: &'a Range<usize>,
    /// The `[defaults]` table, or the drone's own when there is none.
    df_table: &'a Range<usize>,
}

impl Pick<'_> {
    fn num(
        self,
        own: &Option<Spanned<f64>>,
        shared: &Option<Spanned<f64>>,
        def: f64,
        def_span: &Range<usize>,
    ) -> Num {
        if own.is_some() {
            num(own, def, self.table)
        } else {
            num(shared, def, if shared.is_some() { self.df_table } else { def_span })
        }
    }
}

/// The name is checked to the characters the command line can take back, since
/// `--occlude NAME:T0-T1` and the like refer to drones by it.
fn check_name(name: &str, dr: &crate::schema::DroneSpec, out: &mut Vec<Diagnostic>) {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        out.push(
            Diagnostic::error(
                dr.name.span(),
                format!("drone name \"{name}\" must be letters, digits, `_` or `-`"),
            )
            .help("the name appears in commands such as `--occlude NAME:T0-T1`; e.g. name = \"cf1\""),
        );
    }
}

/// The drone's URI, the `[[radio]]` it goes through, and whether that link is usable.
fn link(
    raw: &RawFleet,
    dr: &crate::schema::DroneSpec,
    radios: &[Radio],
    out: &mut Vec<Diagnostic>,
) -> (Option<DroneUri>, Option<usize>, bool) {
    match dr.uri.get_ref().parse::<DroneUri>() {
        Err(e) => {
            out.push(Diagnostic::error(dr.uri.span(), format!("bad URI: {e}")).help(
                "e.g. uri = \"radio://0/80/2M/E7E7E7E701\", or uri = \"udp://127.0.0.1:19850\" for a simulated drone",
            ));
            (None, None, false)
        }
        Ok(DroneUri::Udp(u)) => (Some(DroneUri::Udp(u)), None, true),
        Ok(DroneUri::Radio(u)) => {
            // With a [[radio]] that did not parse, "no such radio" would only mislead; and a
            // disabled spare may name a radio that is not plugged in today.
            let enabled = dr.enabled.as_ref().is_none_or(|b| *b.get_ref());
            let mut sink = Vec::new();
            let sink = if raw.failed("radio") || !enabled { &mut sink } else { &mut *out };
            let radio = find_radio(&u, radios, dr.uri.span(), sink);
            let ok = radio.is_some();
            (Some(DroneUri::Radio(u)), radio, ok)
        }
    }
}

/// The per-drone numbers that may come from `[defaults]`.
struct Inherited {
    takeoff_height: f64,
    /// Where the takeoff height came from, for `DroneSpans`.
    takeoff_span: Range<usize>,
    start_tolerance: f64,
    log_rate_hz: f64,
    status_rate_hz: f64,
}

/// The takeoff height falls back to the arena's `flight_altitude` rather than a built-in
/// number, so one setting moves every drone that does not set its own.
fn inherited(
    raw: &RawFleet,
    dr: &crate::schema::DroneSpec,
    df: &crate::schema::DefaultsSpec,
    arena: &Arena,
    pick: Pick<'_>,
    out: &mut Vec<Diagnostic>,
) -> Inherited {
    let table = pick.table;
    // A height inherited from the arena points there, so one bad altitude is one error.
    let altitude_span = raw
        .arena
        .as_ref()
        .map_or(table.clone(), |a| a.get_ref().flight_altitude.as_ref().map_or(a.span(), Spanned::span));
    let takeoff = pick.num(&dr.takeoff_height, &df.takeoff_height, arena.flight_altitude, &altitude_span);
    let takeoff_span = takeoff.span.clone();
    let takeoff_height = within(
        out,
        "takeoff_height",
        takeoff,
        arena.flight_altitude,
        (MIN_TAKEOFF_HEIGHT_M, MAX_HEIGHT_M),
        "metres",
        "clear of the floor, below the highest ceiling",
    );
    let tol = pick.num(&dr.start_tolerance, &df.start_tolerance, d::START_TOLERANCE, table);
    let tol_max = Max(1.0, "a drone a metre off its start stands somewhere else");
    let start_tolerance = positive(out, "start_tolerance", tol, d::START_TOLERANCE, "metres", tol_max);
    let lib = "crazyflie-lib's log periods of 10 ms to 2.55 s";
    let log = pick.num(&dr.log_rate_hz, &df.log_rate_hz, d::LOG_RATE_HZ, table);
    let log_rate_hz = within(out, "log_rate_hz", log, d::LOG_RATE_HZ, LOG_RATE_HZ, "Hz", lib);
    let status = pick.num(&dr.status_rate_hz, &df.status_rate_hz, d::STATUS_RATE_HZ, table);
    let status_rate_hz = within(out, "status_rate_hz", status, d::STATUS_RATE_HZ, LOG_RATE_HZ, "Hz", lib);
    Inherited { takeoff_height, takeoff_span, start_tolerance, log_rate_hz, status_rate_hz }
}

/// `rigid_body`: the drone's name unless given. An empty name or a negative id is reported
/// but kept, so later checks still see what the file says.
fn rigid_body(dr: &crate::schema::DroneSpec, name: &str, out: &mut Vec<Diagnostic>) -> RigidBody {
    match &dr.rigid_body {
        None => RigidBody::Name(name.to_owned()),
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
