//! `[planner]`: the method, its policy and gains, and the planner's constants.

use std::path::PathBuf;
use std::str::FromStr;

use rpf_planner::{MethodName, Params, PolicySource};
use toml::Spanned;

use super::{MAX_DISTANCE_M, Max, non_negative, num, positive, within};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Gains, LegMode, Planner, defaults as d};
use crate::schema::RawFleet;

pub(super) fn planner(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> Planner {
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
    let pos = |out: &mut Vec<Diagnostic>, key: &str, v: &Option<Spanned<f64>>, def: f64, unit: &str, max| {
        positive(out, key, num(v, def, &table), def, unit, max)
    };
    let rate = num(&p.rate_hz, d::PLANNER_RATE_HZ, &table);
    let rate_hz = within(
        out,
        "rate_hz",
        rate,
        d::PLANNER_RATE_HZ,
        (4.0, 100.0),
        "Hz",
        "at least two setpoints per 0.5 s of the firmware's setpoint watchdog",
    );
    let far = Max(MAX_DISTANCE_M, "farther than any two points of the largest arena");
    let gain = Max(1000.0, "far beyond the paper's constants");
    let params = Params {
        speed: pos(out, "speed", &p.speed, dp.speed, "m/s", Max(1.0, "the firmware's xyVelMax")),
        safety_radius: pos(
            out,
            "safety_radius",
            &p.safety_radius,
            dp.safety_radius,
            "metres",
            Max(2.0, "a Crazyflie is 0.1 m across"),
        ),
        detection_range: pos(out, "detection_range", &p.detection_range, dp.detection_range, "metres", far),
        influence_range: pos(out, "influence_range", &p.influence_range, dp.influence_range, "metres", far),
        wall_threshold: non_negative(
            out,
            "wall_threshold",
            num(&p.wall_threshold, dp.wall_threshold, &table),
            dp.wall_threshold,
            "",
            gain,
        ),
        goal_range: pos(out, "goal_range", &p.goal_range, dp.goal_range, "metres", far),
    };
    let eta = non_negative(out, "eta", num(&p.eta, d::APF_GAINS.0, &table), d::APF_GAINS.0, "", gain);
    let lambda =
        non_negative(out, "lambda", num(&p.lambda, d::APF_GAINS.1, &table), d::APF_GAINS.1, "", gain);
    let policy = policy(p, method, out);
    let lookahead = num(&p.lookahead_s, d::LOOKAHEAD_S, &table);
    let lookahead_s =
        non_negative(out, "lookahead_s", lookahead, d::LOOKAHEAD_S, "s", Max(5.0, "seconds of travel ahead"));
    let gains = gains(p, &table, out);
    let legs = match p.legs.as_ref().map(|l| (l.get_ref().as_str(), l.span())) {
        None | Some(("together", _)) => LegMode::Together,
        Some(("independent", _)) => LegMode::Independent,
        Some((other, span)) => {
            out.push(
                Diagnostic::error(span, format!("`legs` must be \"together\" or \"independent\", is {other:?}"))
                    .help("\"together\": every drone waits at each leg until all have arrived; \"independent\": each goes on alone"),
            );
            LegMode::Together
        }
    };
    Planner { method, policy, rate_hz, lookahead_s, params, apf_gains: (eta, lambda), gains, legs }
}

/// `policy`: a file the user names, else the shipped policy of the method's kind. An empty
/// path is refused here rather than resolved to the fleet file's folder.
fn policy(p: &crate::schema::PlannerSpec, method: MethodName, out: &mut Vec<Diagnostic>) -> PolicySource {
    match &p.policy {
        None => PolicySource::Shipped(d::policy(method)),
        Some(s) if s.get_ref().trim().is_empty() => {
            out.push(Diagnostic::error(s.span(), "`policy` is empty").help(
                "name an ONNX file (relative to this file), or leave `policy` out to fly the shipped one",
            ));
            PolicySource::Shipped(d::policy(method))
        }
        Some(s) => PolicySource::File(PathBuf::from(s.get_ref())),
    }
}

/// `gains`, `correlation_s` and `seed`: the last two belong to sampled gains only.
fn gains(p: &crate::schema::PlannerSpec, table: &std::ops::Range<usize>, out: &mut Vec<Diagnostic>) -> Gains {
    let correlation = num(&p.correlation_s, d::CORRELATION_S, table);
    let correlation_s =
        positive(out, "correlation_s", correlation, d::CORRELATION_S, "seconds", Max(3600.0, "an hour"));
    let seed = p.seed.as_ref().map_or(0, |s| *s.get_ref());
    match p.gains.as_ref().map(|g| (g.get_ref().as_str(), g.span())) {
        None | Some(("sampled", _)) => Gains::Sampled { correlation_s, seed },
        Some(("mean", _)) => {
            let given = [
                ("correlation_s", p.correlation_s.as_ref().map(Spanned::span)),
                ("seed", p.seed.as_ref().map(Spanned::span)),
            ];
            for (key, span) in given {
                if let Some(span) = span {
                    out.push(
                        Diagnostic::warning(span, format!("`{key}` only matters with gains = \"sampled\""))
                            .help(format!("remove {key}, or set gains = \"sampled\"")),
                    );
                }
            }
            Gains::Mean
        }
        Some((other, span)) => {
            out.push(
                Diagnostic::error(span, format!("unknown `gains` = \"{other}\""))
                    .help("set gains = \"sampled\" (drawn from the policy, the default) or \"mean\""),
            );
            Gains::default()
        }
    }
}
