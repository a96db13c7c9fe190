//! Live control: goals and commands from the view's clients, as [`LiveRequest`]s for the
//! station loop, which validates each against the flight and answers it.
//!
//! Two ways in, both JSON (`docs/live.md`):
//! - services (`goal`, `goals`, `land`, `takeoff`, `land_all`, `emergency_stop`,
//!   `hold_all`, `resume_all`), answered with the outcome, a refusal as the call's error;
//! - messages a client publishes on `/goal` (`{"drone": "cf1", "x": 1.0, "y": -0.5}`) or on
//!   `/goal/<drone>`, which is what Foxglove's 3D panel publishes a clicked point or pose to
//!   (`geometry_msgs` `PointStamped` or `PoseStamped` in JSON); answered with a status
//!   message to that client.
//!
//! A request this module cannot read is answered here; only well-formed ones reach the
//! station. With control off (bound beyond loopback without the operator's leave), every
//! request is answered with why, and none reaches the station.

use std::net::SocketAddr;

use foxglove::websocket::service::{Handler, Request as Call, Responder, Service, ServiceSchema};
use foxglove::websocket::{Client, ClientChannel, ServerListener, Status};
use serde::Deserialize;
use serde_json::Value;
use tokio::sync::mpsc;

/// Topic a client publishes goals on; `/goal/<drone>` names the drone in the topic.
pub const GOAL_TOPIC: &str = "/goal";

/// What a client asks of the flight.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// Fly `drone` to (`x`, `y`), m, and land there.
    Goal(GoalRequest),
    /// Goals for several drones, checked together and taken or refused as one.
    Goals(Vec<GoalRequest>),
    /// Land one drone.
    Land {
        /// The drone's name.
        drone: String,
    },
    /// Take a landed drone off again.
    TakeOff {
        /// The drone's name.
        drone: String,
    },
    /// Land every drone (as Ctrl-C).
    LandAll,
    /// Motors off on every drone (as a second Ctrl-C).
    EmergencyStop,
    /// Motors off on one drone; the others fly on.
    StopDrone {
        /// The drone's name.
        drone: String,
    },
    /// Every flying drone holds where it is.
    HoldAll,
    /// The held drones fly on.
    ResumeAll,
}

/// One goal: a drone, where it goes and (optionally) the height it flies the leg at.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalRequest {
    /// The drone's name in the fleet file.
    pub drone: String,
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    /// The leg's height, m; `None` keeps the height it flies at.
    pub z: Option<f64>,
}

/// A request with its client and the way back to it.
pub struct LiveRequest {
    /// What is asked.
    pub request: Request,
    /// Who asked: the client's id on the server and the address the server is bound to (the
    /// SDK does not give a client's own address).
    pub client: String,
    reply: Reply,
}

enum Reply {
    Service(Responder),
    Status(Client),
}

impl LiveRequest {
    /// Answers the client: `Ok` with what was done, `Err` with why nothing was.
    pub fn answer(self, outcome: Result<String, String>) {
        answer(self.reply, outcome, None);
    }

    /// [`LiveRequest::answer`], a service's answer saying the station time `t` (s) the
    /// flight took the command at: a client then knows which `/station/drones` rows were
    /// published after it (`t` greater), as the two may reach it out of order.
    pub fn answer_at(self, t: f64, outcome: Result<String, String>) {
        answer(self.reply, outcome, Some(t));
    }
}

fn answer(reply: Reply, outcome: Result<String, String>, t: Option<f64>) {
    match (reply, outcome) {
        (Reply::Service(r), Ok(text)) => {
            let mut answer = serde_json::json!({ "accepted": true, "message": text });
            if let Some(t) = t.filter(|t| t.is_finite()) {
                answer["t"] = serde_json::json!(t);
            }
            r.respond_ok(answer.to_string());
        }
        (Reply::Service(r), Err(why)) => r.respond_err(why),
        (Reply::Status(c), Ok(text)) => c.send_status(Status::info(text)),
        (Reply::Status(c), Err(why)) => c.send_status(Status::error(why)),
    }
}

/// Lets requests through to the station, or answers them itself.
#[derive(Clone)]
pub(crate) struct Gate {
    tx: mpsc::UnboundedSender<LiveRequest>,
    control: bool,
    bound: SocketAddr,
}

impl Gate {
    pub(crate) fn new(tx: mpsc::UnboundedSender<LiveRequest>, control: bool, bound: SocketAddr) -> Self {
        Gate { tx, control, bound }
    }

    /// The request for the station, or why the gate answers it itself.
    fn admit(&self, parsed: Result<Request, String>) -> Result<Request, String> {
        if !self.control {
            return Err(format!(
                "live control is off: the view is served on {}, beyond loopback, and rpf was not started with --live-control",
                self.bound
            ));
        }
        parsed
    }

    fn submit(&self, client: String, parsed: Result<Request, String>, reply: Reply) {
        match self.admit(parsed) {
            Err(why) => answer(reply, Err(why), None),
            Ok(request) => {
                if let Err(mpsc::error::SendError(r)) = self.tx.send(LiveRequest { request, client, reply }) {
                    answer(r.reply, Err("the flight is over".to_owned()), None);
                }
            }
        }
    }

    fn client(&self, id: impl std::fmt::Display) -> String {
        format!("client {id} on {}", self.bound)
    }
}

impl ServerListener for Gate {
    fn on_message_data(&self, client: Client, channel: &ClientChannel, payload: &[u8]) {
        let Some(named) = goal_topic(&channel.topic) else {
            let why = format!("rpf takes no messages on {}: publish goals on {GOAL_TOPIC}", channel.topic);
            return client.send_status(Status::warning(why));
        };
        let parsed = if channel.encoding == "json" {
            parse_goal(named, payload)
        } else {
            Err(format!("goals are JSON, not {}", channel.encoding))
        };
        self.submit(self.client(client.id()), parsed, Reply::Status(client));
    }
}

/// `Some(None)` for `/goal`, `Some(Some(drone))` for `/goal/<drone>`.
fn goal_topic(topic: &str) -> Option<Option<&str>> {
    match topic.strip_prefix(GOAL_TOPIC)? {
        "" => Some(None),
        rest => rest.strip_prefix('/').filter(|d| !d.is_empty()).map(Some),
    }
}

/// A goal from its JSON: `{"drone", "x", "y"}`, or a `PointStamped` (`point.x`) or
/// `PoseStamped` (`pose.position.x`) when the topic names the drone.
pub fn parse_goal(drone_in_topic: Option<&str>, payload: &[u8]) -> Result<Request, String> {
    let value: Value =
        serde_json::from_slice(payload).map_err(|e| format!("a goal is a JSON object: {e}"))?;
    let drone = match (drone_in_topic, value.get("drone")) {
        (Some(t), Some(Value::String(d))) if t != d => {
            return Err(format!("a goal on {GOAL_TOPIC}/{t} names another drone, \"{d}\": nothing was sent"));
        }
        (_, Some(Value::String(d))) => d.clone(),
        (Some(d), None) => d.to_owned(),
        (_, Some(other)) => return Err(format!("\"drone\" is a name, not {other}")),
        (None, None) => return Err("a goal names its \"drone\"".to_owned()),
    };
    let xy = ["", "/point", "/pose/position"].iter().find_map(|base| {
        let x = value.pointer(&format!("{base}/x"))?.as_f64()?;
        let y = value.pointer(&format!("{base}/y"))?.as_f64()?;
        Some((x, y))
    });
    let (x, y) = xy.ok_or("a goal has numbers \"x\" and \"y\" (m)")?;
    // Only a goal of rpf's own shape gives a height: a clicked point's z is the floor's.
    let z = match value.get("z") {
        None | Some(Value::Null) => None,
        Some(z) => Some(z.as_f64().ok_or("a goal's \"z\" is a number (m)")?),
    };
    Ok(Request::Goal(GoalRequest { drone, x, y, z }))
}

/// A batch of goals: `{"goals": [{"drone", "x", "y", "z"?}, …]}`.
fn parse_goals(payload: &[u8]) -> Result<Request, String> {
    let value: Value =
        serde_json::from_slice(payload).map_err(|e| format!("goals: the request is not JSON: {e}"))?;
    let Some(Value::Array(items)) = value.get("goals") else {
        return Err("goals takes {\"goals\": [{\"drone\": name, \"x\": m, \"y\": m}, …]}".to_owned());
    };
    if items.is_empty() {
        return Err("goals: the list is empty".to_owned());
    }
    let mut goals = Vec::with_capacity(items.len());
    for (k, item) in items.iter().enumerate() {
        let bytes = serde_json::to_vec(item).map_err(|e| e.to_string())?;
        match parse_goal(None, &bytes) {
            Ok(Request::Goal(g)) => goals.push(g),
            Ok(_) => return Err(format!("goals: goal {} is not a goal", k + 1)),
            Err(why) => return Err(format!("goals: goal {}: {why}", k + 1)),
        }
    }
    Ok(Request::Goals(goals))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DroneArg {
    drone: String,
}

/// The request a service call asks for, from its JSON payload.
pub fn parse_call(service: &str, payload: &[u8]) -> Result<Request, String> {
    let empty = payload.iter().all(u8::is_ascii_whitespace);
    let no_args = || {
        if empty {
            return Ok(());
        }
        match serde_json::from_slice::<Value>(payload) {
            Ok(Value::Object(m)) if m.is_empty() => Ok(()),
            Ok(_) => Err(format!("{service} takes no arguments: send {{}}")),
            Err(e) => Err(format!("{service}: the request is not JSON: {e}")),
        }
    };
    match service {
        "goal" => parse_goal(None, payload),
        "goals" => parse_goals(payload),
        "land" => serde_json::from_slice::<DroneArg>(payload)
            .map(|a| Request::Land { drone: a.drone })
            .map_err(|e| format!("land takes {{\"drone\": name}}: {e}")),
        "takeoff" => serde_json::from_slice::<DroneArg>(payload)
            .map(|a| Request::TakeOff { drone: a.drone })
            .map_err(|e| format!("takeoff takes {{\"drone\": name}}: {e}")),
        "land_all" => no_args().map(|()| Request::LandAll),
        "emergency_stop" if no_args().is_ok() => Ok(Request::EmergencyStop),
        "emergency_stop" => serde_json::from_slice::<DroneArg>(payload)
            .map(|a| Request::StopDrone { drone: a.drone })
            .map_err(|e| format!("emergency_stop takes {{}} (every drone) or {{\"drone\": name}}: {e}")),
        "hold_all" => no_args().map(|()| Request::HoldAll),
        "resume_all" => no_args().map(|()| Request::ResumeAll),
        other => Err(format!("no service {other}")),
    }
}

/// The services' names, each with its request schema (JSON Schema).
pub const SERVICES: [(&str, &str); 8] = [
    ("goal", GOAL_SCHEMA),
    ("goals", GOALS_SCHEMA),
    ("land", LAND_SCHEMA),
    ("takeoff", LAND_SCHEMA),
    ("land_all", EMPTY_SCHEMA),
    ("emergency_stop", STOP_SCHEMA),
    ("hold_all", EMPTY_SCHEMA),
    ("resume_all", EMPTY_SCHEMA),
];

const GOAL_SCHEMA: &str = r#"{"title":"rpf.live.Goal","type":"object","required":["drone","x","y"],"properties":{"drone":{"type":"string"},"x":{"type":"number","description":"m"},"y":{"type":"number","description":"m"},"z":{"type":"number","description":"the leg's height, m (optional)"}}}"#;
const GOALS_SCHEMA: &str = r#"{"title":"rpf.live.Goals","type":"object","required":["goals"],"properties":{"goals":{"type":"array","items":{"title":"rpf.live.Goal","type":"object","required":["drone","x","y"],"properties":{"drone":{"type":"string"},"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}}}}"#;
const STOP_SCHEMA: &str = r#"{"title":"rpf.live.Stop","type":"object","properties":{"drone":{"type":"string","description":"one drone; none: every drone"}}}"#;
const LAND_SCHEMA: &str = r#"{"title":"rpf.live.Land","type":"object","required":["drone"],"properties":{"drone":{"type":"string"}}}"#;
const EMPTY_SCHEMA: &str = r#"{"title":"rpf.live.Empty","type":"object","properties":{}}"#;
const ANSWER_SCHEMA: &str = r#"{"title":"rpf.live.Answer","type":"object","properties":{"accepted":{"type":"boolean"},"message":{"type":"string"},"t":{"type":"number","description":"station time the flight took it, s"}}}"#;

struct ServiceHandler {
    gate: Gate,
}

impl Handler for ServiceHandler {
    fn call(&self, call: Call, responder: Responder) {
        let parsed = if call.encoding() == "json" || call.payload().is_empty() {
            parse_call(call.service_name(), call.payload())
        } else {
            Err(format!("requests are JSON, not {}", call.encoding()))
        };
        self.gate.submit(self.gate.client(call.client_id()), parsed, Reply::Service(responder));
    }
}

pub(crate) fn services(gate: &Gate) -> Vec<Service> {
    SERVICES
        .iter()
        .map(|(name, schema)| {
            let schema = ServiceSchema::new(format!("rpf.live.{name}"))
                .with_request(
                    "json",
                    foxglove::Schema::new(
                        format!("rpf.live.{name}.Request"),
                        "jsonschema",
                        schema.as_bytes(),
                    ),
                )
                .with_response(
                    "json",
                    foxglove::Schema::new("rpf.live.Answer", "jsonschema", ANSWER_SCHEMA.as_bytes()),
                );
            Service::builder(*name, schema).handler(ServiceHandler { gate: gate.clone() })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goals_read_from_every_shape_a_client_sends() {
        let goal = |d: &str, x, y| Request::Goal(GoalRequest { drone: d.into(), x, y, z: None });
        assert_eq!(parse_goal(None, br#"{"drone":"cf1","x":1.5,"y":-0.5}"#), Ok(goal("cf1", 1.5, -0.5)));
        let point = br#"{"header":{"frame_id":"world"},"point":{"x":0.25,"y":2,"z":0}}"#;
        assert_eq!(parse_goal(Some("cf2"), point), Ok(goal("cf2", 0.25, 2.0)));
        let pose = br#"{"pose":{"position":{"x":-1,"y":0.5,"z":1},"orientation":{"w":1}}}"#;
        assert_eq!(parse_goal(Some("cf3"), pose), Ok(goal("cf3", -1.0, 0.5)));
        // A clicked point's z is the floor's, never a height; rpf's own shape may give one.
        let with_z = parse_goal(None, br#"{"drone":"cf1","x":1,"y":0,"z":1.4}"#).unwrap();
        assert_eq!(with_z, Request::Goal(GoalRequest { drone: "cf1".into(), x: 1.0, y: 0.0, z: Some(1.4) }));
        assert_eq!(goal_topic("/goal"), Some(None));
        assert_eq!(goal_topic("/goal/cf4"), Some(Some("cf4")));
        assert_eq!(goal_topic("/goal/"), None);
        assert_eq!(goal_topic("/goals"), None);
    }

    #[test]
    fn control_off_refuses_every_request_with_why_and_passes_none_on() {
        let (tx, mut rx) = mpsc::unbounded_channel();
        let bound: SocketAddr = "192.0.2.7:8765".parse().unwrap();
        let off = Gate::new(tx.clone(), false, bound);
        let why = off.admit(Ok(Request::EmergencyStop)).unwrap_err();
        assert!(
            why.contains("live control is off")
                && why.contains("192.0.2.7:8765")
                && why.contains("--live-control")
        );
        assert!(off.admit(parse_call("goal", br#"{"drone":"cf1","x":0,"y":0}"#)).is_err());
        let on = Gate::new(tx, true, bound);
        assert_eq!(on.admit(Ok(Request::HoldAll)), Ok(Request::HoldAll));
        assert!(rx.try_recv().is_err(), "admitting sends nothing by itself");
    }

    #[test]
    fn malformed_requests_are_answered_with_what_is_wrong() {
        assert!(parse_goal(None, br#"{"x":1,"y":2}"#).unwrap_err().contains("names its \"drone\""));
        assert!(
            parse_goal(None, br#"{"drone":"cf1","x":"a","y":2}"#).unwrap_err().contains("\"x\" and \"y\"")
        );
        assert!(parse_goal(None, b"\xff").unwrap_err().contains("JSON"));
        assert!(parse_goal(None, br#"{"drone":7,"x":1,"y":2}"#).unwrap_err().contains("is a name"));
        let other = parse_goal(Some("cf1"), br#"{"drone":"cf2","x":1,"y":2}"#).unwrap_err();
        assert!(other.contains("names another drone, \"cf2\""), "{other}");
        assert!(parse_goal(Some("cf1"), br#"{"drone":"cf1","x":1,"y":2}"#).is_ok());
        assert!(parse_call("land", br#"{}"#).unwrap_err().contains("land takes"));
        assert!(parse_call("hold_all", br#"{"now":true}"#).unwrap_err().contains("no arguments"));
        assert!(parse_call("fly_away", b"").unwrap_err().contains("no service"));
        assert_eq!(parse_call("land_all", b""), Ok(Request::LandAll));
        assert_eq!(parse_call("resume_all", b"{}"), Ok(Request::ResumeAll));
        assert_eq!(parse_call("land", br#"{"drone":"cf2"}"#), Ok(Request::Land { drone: "cf2".into() }));
        assert_eq!(
            parse_call("takeoff", br#"{"drone":"cf2"}"#),
            Ok(Request::TakeOff { drone: "cf2".into() })
        );
        assert_eq!(parse_call("emergency_stop", b"{}"), Ok(Request::EmergencyStop));
        assert_eq!(
            parse_call("emergency_stop", br#"{"drone":"cf3"}"#),
            Ok(Request::StopDrone { drone: "cf3".into() })
        );
        assert!(parse_call("emergency_stop", br#"{"now":1}"#).unwrap_err().contains("emergency_stop takes"));
        assert!(
            parse_goal(None, br#"{"drone":"cf1","x":1,"y":2,"z":"high"}"#).unwrap_err().contains("\"z\"")
        );
    }

    #[test]
    fn a_batch_of_goals_reads_every_goal_or_says_which_is_wrong() {
        let swap = br#"{"goals":[{"drone":"cf1","x":1,"y":0},{"drone":"cf2","x":-1,"y":0,"z":1.2}]}"#;
        let Ok(Request::Goals(goals)) = parse_call("goals", swap) else { panic!("not read") };
        assert_eq!(goals.len(), 2);
        assert_eq!((goals[1].drone.as_str(), goals[1].x, goals[1].z), ("cf2", -1.0, Some(1.2)));
        let bad = parse_call("goals", br#"{"goals":[{"drone":"cf1","x":1,"y":0},{"x":1,"y":0}]}"#);
        assert!(bad.unwrap_err().contains("goal 2: a goal names its \"drone\""));
        assert!(parse_call("goals", br#"{"goals":[]}"#).unwrap_err().contains("empty"));
        assert!(parse_call("goals", br#"[1]"#).unwrap_err().contains("goals takes"));
    }
}
