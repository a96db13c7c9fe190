//! `[mocap]` and `[[radio]]`: addresses, ports, channels, datarates and pose rates.

use std::net::{IpAddr, Ipv4Addr};
use std::str::FromStr;

use toml::Spanned;

use super::{Max, RadioSpans, Spans, checked, num, positive, span_of, within};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Mocap, Radio, defaults as d};
use crate::schema::{PositionSource, Transmission, UpAxis};
use crate::uri::{Datarate, MAX_CHANNEL};

/// The highest channel whose 2 MHz-wide signal (±1 MHz) stays inside the 2400–2483.5 MHz band.
pub(crate) const MAX_BAND_CHANNEL: u8 = 82;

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

pub(super) fn mocap(m: &Spanned<crate::schema::MocapSpec>, out: &mut Vec<Diagnostic>) -> Mocap {
    let table = m.span();
    let m = m.get_ref();
    let source = m.source.as_ref().map_or(PositionSource::Natnet, |s| *s.get_ref());
    if source == PositionSource::Onboard {
        return onboard(m, table, out);
    }
    let any = IpAddr::V4(Ipv4Addr::UNSPECIFIED);
    let server = match &m.server {
        Some(server) => ip(out, "server", server, "192.168.1.10").unwrap_or(any),
        None => {
            out.push(
                Diagnostic::error(table.start..table.start, "[mocap] has no `server`: the Motive PC's address")
                    .help("add server = \"192.168.1.10\" (your Motive PC), or source = \"onboard\" for drones that position themselves (docs/fleet.md)"),
            );
            any
        }
    };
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
    let rate_hz =
        within(out, "rate_hz", rate, d::MOCAP_RATE_HZ, (1.0, 1000.0), "Hz", "Motive's camera frame rate");
    Mocap {
        source,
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

/// `source = "onboard"`: only `rate_hz` (the pose log block's) means anything; a NatNet key
/// is a warning, since the lab may be switching sources and nothing is lost by ignoring it.
fn onboard(m: &crate::schema::MocapSpec, table: std::ops::Range<usize>, out: &mut Vec<Diagnostic>) -> Mocap {
    let natnet_keys = [
        ("server", m.server.as_ref().map(Spanned::span)),
        ("local_interface", m.local_interface.as_ref().map(Spanned::span)),
        ("transmission", m.transmission.as_ref().map(Spanned::span)),
        ("multicast_group", m.multicast_group.as_ref().map(Spanned::span)),
        ("command_port", m.command_port.as_ref().map(Spanned::span)),
        ("data_port", m.data_port.as_ref().map(Spanned::span)),
        ("up_axis", m.up_axis.as_ref().map(Spanned::span)),
    ];
    for (key, span) in natnet_keys {
        if let Some(span) = span {
            out.push(
                Diagnostic::warning(
                    span,
                    format!("`{key}` is for Motive and unused with source = \"onboard\""),
                )
                .help("the drones' own estimates position them; remove the key, or set source = \"natnet\""),
            );
        }
    }
    let rate = num(&m.rate_hz, d::ONBOARD_RATE_HZ, &table);
    let rate_hz = within(
        out,
        "rate_hz",
        rate,
        d::ONBOARD_RATE_HZ,
        (1.0, d::ONBOARD_RATE_MAX_HZ),
        "Hz",
        "the pose log block's rate with source = \"onboard\"; log periods are whole 10 ms",
    );
    Mocap {
        source: PositionSource::Onboard,
        server: IpAddr::V4(Ipv4Addr::LOCALHOST),
        local_interface: IpAddr::V4(Ipv4Addr::UNSPECIFIED),
        transmission: Transmission::Multicast,
        multicast_group: Ipv4Addr::from(d::MULTICAST_GROUP),
        command_port: d::COMMAND_PORT,
        data_port: d::DATA_PORT,
        up_axis: UpAxis::Z,
        rate_hz,
    }
}

pub(super) fn radio(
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
    if mocap.onboard()
        && let Some(key) = [
            ("pose_broadcast", r.pose_broadcast.as_ref().map(Spanned::span)),
            ("pose_orientation", r.pose_orientation.as_ref().map(Spanned::span)),
            ("pose_rate_hz", r.pose_rate_hz.as_ref().map(Spanned::span)),
        ]
        .into_iter()
        .find_map(|(k, s)| s.map(|s| (k, s)))
    {
        out.push(
            Diagnostic::warning(
                key.1,
                format!(
                    "`{}` sets how Motive's poses are forwarded, and none are with source = \"onboard\"",
                    key.0
                ),
            )
            .help("remove the key, or set [mocap] source = \"natnet\""),
        );
    }
    // With source = "onboard" no pose is forwarded: the rate is unused (and warned about).
    let pose_rate_hz = checked(
        out,
        pose_rate,
        mocap.rate_hz,
        |v| mocap.onboard() || (v >= 1.0 && v <= mocap.rate_hz),
        |v| {
            (
                format!("`pose_rate_hz` must lie in [1, {}] Hz (the mocap rate), is {v}", mocap.rate_hz),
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
        Max(2000.0, "twice what a Crazyradio moves in its 1 ms USB intervals"),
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

/// With `source = "onboard"` a pose is as old as the last log sample, so `pose_stale_s` must
/// span two log periods: one lost log packet must not hold the fleet.
pub(super) fn onboard_staleness(
    raw: &super::RawFleet,
    mocap: &Mocap,
    pose_stale_s: f64,
    out: &mut Vec<Diagnostic>,
) {
    let period = 1.0 / mocap.rate_hz;
    if !mocap.onboard() || pose_stale_s >= 2.0 * period - 1e-9 {
        return;
    }
    let stale = raw.safety.as_ref().and_then(|s| s.get_ref().pose_stale_s.as_ref().map(Spanned::span));
    let rate = raw.mocap.as_ref().and_then(|m| m.get_ref().rate_hz.as_ref().map(Spanned::span));
    let Some(span) = stale.or(rate).or_else(|| raw.mocap.as_ref().map(Spanned::span)) else { return };
    out.push(
        Diagnostic::error(
            span,
            format!(
                "`pose_stale_s` ({pose_stale_s} s) is shorter than two pose log periods ({:.3} s at rate_hz = {} with source = \"onboard\"): every lost log packet would hold the drone",
                2.0 * period,
                mocap.rate_hz
            ),
        )
        .help(format!("raise [mocap] rate_hz to at least {:.0}, or pose_stale_s to {:.2}", (2.0 / pose_stale_s).ceil(), 2.0 * period)),
    );
}
