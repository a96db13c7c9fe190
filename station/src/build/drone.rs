//! `[[drone]]` with `[defaults]`: names, URIs and the radio each goes through, rigid bodies,
//! starts, goals and per-drone rates.

use std::ops::Range;

use toml::Spanned;

use super::DroneSpans;
use super::arena_planner_safety::v2;
use super::{LOG_RATE_HZ, MAX_HEIGHT_M, MIN_TAKEOFF_HEIGHT_M, Max, Spans, num, positive, span_of, within};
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
    let (uri, radio, link_ok) = match dr.uri.get_ref().parse::<DroneUri>() {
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
    };
    // A height inherited from the arena points there, so one bad altitude is one error.
    let altitude_span = raw
        .arena
        .as_ref()
        .map_or(table.clone(), |a| a.get_ref().flight_altitude.as_ref().map_or(a.span(), Spanned::span));
    let takeoff = pick(&dr.takeoff_height, &df.takeoff_height, arena.flight_altitude, &altitude_span);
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
    let tol = pick(&dr.start_tolerance, &df.start_tolerance, d::START_TOLERANCE, &table);
    let tol_max = Max(1.0, "a drone a metre off its start stands somewhere else");
    let start_tolerance = positive(out, "start_tolerance", tol, d::START_TOLERANCE, "metres", tol_max);
    let lib = "crazyflie-lib's log periods of 10 ms to 2.55 s";
    let log = pick(&dr.log_rate_hz, &df.log_rate_hz, d::LOG_RATE_HZ, &table);
    let log_rate_hz = within(out, "log_rate_hz", log, d::LOG_RATE_HZ, LOG_RATE_HZ, "Hz", lib);
    let status = pick(&dr.status_rate_hz, &df.status_rate_hz, d::STATUS_RATE_HZ, &table);
    let status_rate_hz = within(out, "status_rate_hz", status, d::STATUS_RATE_HZ, LOG_RATE_HZ, "Hz", lib);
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
        goal: super::legs::first_span(&legs),
        legs: legs.spans.clone(),
        takeoff_height: takeoff_span,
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
        start_tolerance,
        legs: legs.goals,
        hold_s: legs.hold_s,
        repeat: legs.repeat,
        takeoff_height,
        enabled: dr.enabled.as_ref().is_none_or(|b| *b.get_ref()),
        log_rate_hz,
        status_rate_hz,
        radio,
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
