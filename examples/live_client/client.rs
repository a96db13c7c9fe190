//! A client of rpf's live view, written from the Foxglove WebSocket protocol's spec
//! (subprotocol `foxglove.sdk.v1`), not from the SDK's own client: what a lab's script in
//! any language does (docs/live.md, "Scripting"). The example and the end-to-end tests
//! share it, so the example's wire code is tested.

use std::collections::{BTreeSet, HashMap};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use foxglove::messages::SceneUpdate;
use prost::Message as _;
use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// How long a service call may take to be answered.
const ANSWER: Duration = Duration::from_secs(10);

/// A connection to the live view, and what it has seen so far.
pub struct Client {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    /// Topic → channel id, as the server advertised them.
    pub channels: HashMap<String, u64>,
    /// Service name → id.
    pub services: HashMap<String, u64>,
    subscriptions: HashMap<u32, String>,
    /// The last `/scene` update.
    pub scene: Option<SceneUpdate>,
    /// Every body `/mocap/tf` has moved.
    pub transformed: BTreeSet<String>,
    /// The last `/station/drones` message.
    pub rows: Option<Value>,
    /// The status messages the server sent this client (answers to `/goal`).
    pub statuses: Vec<String>,
    answers: HashMap<u32, Result<Value, String>>,
    next_call: u32,
    /// The server closed the connection (the flight is over).
    pub closed: bool,
}

impl Client {
    /// Connects to `url` (`ws://127.0.0.1:8765`).
    pub fn connect(url: &str) -> Result<Client, String> {
        let mut request = url.into_client_request().map_err(|e| format!("{url}: {e}"))?;
        let protocol = "foxglove.sdk.v1".parse().map_err(|_| "a header value")?;
        request.headers_mut().insert("Sec-WebSocket-Protocol", protocol);
        let (mut ws, _) = tungstenite::connect(request).map_err(|e| format!("{url}: {e}"))?;
        if let MaybeTlsStream::Plain(s) = ws.get_mut() {
            s.set_read_timeout(Some(Duration::from_millis(200))).map_err(|e| e.to_string())?;
        }
        Ok(Client {
            ws,
            channels: HashMap::new(),
            services: HashMap::new(),
            subscriptions: HashMap::new(),
            scene: None,
            transformed: BTreeSet::new(),
            rows: None,
            statuses: Vec::new(),
            answers: HashMap::new(),
            next_call: 1,
            closed: false,
        })
    }

    /// Reads messages until `done` holds (true), `within` passes or the server closes.
    pub fn until(&mut self, within: Duration, done: impl Fn(&Client) -> bool) -> bool {
        let deadline = Instant::now() + within;
        while !done(self) {
            if self.closed || Instant::now() > deadline {
                return false;
            }
            self.read();
        }
        true
    }

    fn read(&mut self) {
        match self.ws.read() {
            Ok(Message::Text(text)) => {
                if let Ok(m) = serde_json::from_str(&text) {
                    self.text(m);
                }
            }
            Ok(Message::Binary(bytes)) => self.binary(&bytes),
            Ok(Message::Close(_)) => self.closed = true,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(_) => self.closed = true,
        }
    }

    fn text(&mut self, m: Value) {
        let list = |key: &str| m[key].as_array().cloned().unwrap_or_default();
        match m["op"].as_str() {
            Some("advertise") => {
                for c in list("channels") {
                    if let (Some(topic), Some(id)) = (c["topic"].as_str(), c["id"].as_u64()) {
                        self.channels.insert(topic.into(), id);
                    }
                }
            }
            Some("advertiseServices") => {
                for s in list("services") {
                    if let (Some(name), Some(id)) = (s["name"].as_str(), s["id"].as_u64()) {
                        self.services.insert(name.into(), id);
                    }
                }
            }
            Some("status") => self.statuses.push(m["message"].as_str().unwrap_or_default().into()),
            Some("serviceCallFailure") => {
                if let Some(call) = m["callId"].as_u64().and_then(|c| u32::try_from(c).ok()) {
                    self.answers.insert(call, Err(m["message"].as_str().unwrap_or_default().into()));
                }
            }
            _ => {}
        }
    }

    fn binary(&mut self, b: &[u8]) {
        let u32_at = |i: usize| b.get(i..i + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]));
        match b.first() {
            // Message data: op, subscription id (u32), log time (u64, ns), payload.
            Some(0x01) => {
                let (Some(topic), Some(payload)) =
                    (u32_at(1).and_then(|s| self.subscriptions.get(&s)), b.get(13..))
                else {
                    return;
                };
                match topic.as_str() {
                    "/scene" => self.scene = SceneUpdate::decode(payload).ok(),
                    "/mocap/tf" => {
                        let tf: Value = serde_json::from_slice(payload).unwrap_or_default();
                        for t in tf["transforms"].as_array().into_iter().flatten() {
                            if let Some(name) = t["child_frame_id"].as_str() {
                                self.transformed.insert(name.to_owned());
                            }
                        }
                    }
                    "/station/drones" => self.rows = serde_json::from_slice(payload).ok(),
                    _ => {}
                }
            }
            // Service call response: op, service id, call id, encoding length, encoding, payload.
            Some(0x03) => {
                let (Some(call), Some(n)) = (u32_at(5), u32_at(9)) else { return };
                let payload = usize::try_from(n).ok().and_then(|n| b.get(13 + n..)).unwrap_or_default();
                let answer =
                    serde_json::from_slice(payload).map_err(|e| format!("an answer that is not JSON: {e}"));
                self.answers.insert(call, answer);
            }
            _ => {}
        }
    }

    /// Subscribes to `topics`, once the server has advertised them.
    pub fn subscribe(&mut self, topics: &[&str]) -> Result<(), String> {
        if !self.until(ANSWER, |c| topics.iter().all(|t| c.channels.contains_key(*t))) {
            return Err(format!("the server advertised no {topics:?}"));
        }
        let mut subscriptions = Vec::new();
        for (t, id) in topics.iter().zip(1u32..) {
            self.subscriptions.insert(id, (*t).to_owned());
            subscriptions.push(json!({"id": id, "channelId": self.channels[*t]}));
        }
        self.send(json!({"op": "subscribe", "subscriptions": subscriptions}))
    }

    fn send(&mut self, m: Value) -> Result<(), String> {
        self.ws.send(Message::Text(m.to_string().into())).map_err(|e| e.to_string())
    }

    /// Calls `service` with a JSON request: its answer, or why it was refused.
    pub fn call(&mut self, service: &str, request: Value) -> Result<Value, String> {
        if !self.until(ANSWER, |c| c.services.contains_key(service)) {
            return Err(format!("the server offers no service {service}"));
        }
        let id = u32::try_from(self.services[service]).map_err(|e| e.to_string())?;
        let call = self.next_call;
        self.next_call += 1;
        let mut b = vec![0x02];
        b.extend(id.to_le_bytes());
        b.extend(call.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(b"json");
        b.extend(request.to_string().as_bytes());
        self.ws.send(Message::Binary(b.into())).map_err(|e| e.to_string())?;
        if !self.until(ANSWER, |c| c.answers.contains_key(&call)) {
            return Err(format!("no answer to {service}"));
        }
        self.answers.remove(&call).unwrap_or_else(|| Err("no answer".into()))
    }

    /// Publishes one JSON message on `topic` through client channel `channel`.
    pub fn publish(&mut self, channel: u32, topic: &str, message: Value) -> Result<(), String> {
        let advert =
            json!({"id": channel, "topic": topic, "encoding": "json", "schemaName": "rpf.live.Goal"});
        self.send(json!({"op": "advertise", "channels": [advert]}))?;
        let mut b = vec![0x01];
        b.extend(channel.to_le_bytes());
        b.extend(message.to_string().as_bytes());
        self.ws.send(Message::Binary(b.into())).map_err(|e| e.to_string())
    }

    /// The drones' rows of the last `/station/drones` message.
    pub fn drones(&self) -> Vec<Value> {
        self.rows.as_ref().and_then(|r| r["drones"].as_array().cloned()).unwrap_or_default()
    }

    /// A drone's phase, as the last `/station/drones` message says it.
    pub fn phase(&self, drone: &str) -> Option<String> {
        let rows = self.drones();
        let row = rows.iter().find(|r| r["name"] == drone)?;
        row["phase"].as_str().map(str::to_owned)
    }
}

/// The example's sequence, a formation change after a hold: once every drone flies, hold
/// them all, send each halfway from its goal to the arena's centre, and let them go on. The
/// fleet lands by itself once all have arrived. Returns what each command was answered.
pub fn shrink_formation(c: &mut Client, within: Duration) -> Result<Vec<String>, String> {
    c.subscribe(&["/station/drones"])?;
    let all_flying = |c: &Client| {
        let rows = c.drones();
        !rows.is_empty() && rows.iter().all(|r| r["phase"] == "flying")
    };
    if !c.until(within, all_flying) {
        return Err(format!("the fleet did not fly: {:?}", c.rows));
    }
    let mut answers = Vec::new();
    let mut say = |what: String, answer: Result<Value, String>| match answer {
        Ok(a) => answers.push(format!("{what}: {}", a["message"].as_str().unwrap_or("taken"))),
        Err(why) => answers.push(format!("{what}: refused: {why}")),
    };
    let answer = c.call("hold_all", json!({}));
    say("hold_all".into(), answer);
    for row in c.drones() {
        let (Some(name), Some(x), Some(y)) =
            (row["name"].as_str(), row["goal"]["x"].as_f64(), row["goal"]["y"].as_f64())
        else {
            continue;
        };
        let answer = c.call("goal", json!({"drone": name, "x": x / 2.0, "y": y / 2.0}));
        say(format!("goal {name} [{:.2}, {:.2}]", x / 2.0, y / 2.0), answer);
    }
    let answer = c.call("resume_all", json!({}));
    say("resume_all".into(), answer);
    Ok(answers)
}
