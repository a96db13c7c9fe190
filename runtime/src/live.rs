//! The station loop's side of the live view (rpf-live): starting it, feeding it what the
//! flight did, and turning its clients' requests into the flight's operator commands.
//!
//! The view also runs unserved when the flight is recorded: its channels (`/scene`, …) are
//! the recording's too, so a recording opened in Foxglove looks like the live view.

use std::net::SocketAddr;

use rpf_live::{Live, LiveRequest, Request};
use rpf_station::{Fleet, OperatorCommand};
use tokio::sync::mpsc;

use crate::Station;
use crate::output;
use crate::record::{Record, RecordTx};
use rpf_station::FlightEvent;

/// Where to serve the live view (`--live`), and whether a client beyond loopback may steer.
#[derive(Clone, Copy, Debug)]
pub struct LiveSetup {
    /// The address to listen on (port 0: a free one).
    pub addr: SocketAddr,
    /// Take goals and commands on an address other than loopback (`--live-control`).
    pub remote_control: bool,
}

/// The view and its requests, if it is served.
pub(crate) struct LiveLink {
    pub(crate) view: Live,
    requests: Option<mpsc::UnboundedReceiver<LiveRequest>>,
}

/// Starts the view: served at `setup` if there is one (a busy port is a warning, never a
/// reason not to fly), recorded into `records` if the flight is recorded; `None` if neither.
pub(crate) async fn start(
    setup: Option<LiveSetup>,
    fleet: &Fleet,
    records: Option<&RecordTx>,
) -> Option<LiveLink> {
    if setup.is_none() && records.is_none() {
        return None;
    }
    let mut view = match Live::new(fleet) {
        Ok(view) => view,
        Err(e) => {
            crate::errln!("warning: {e}: no live view");
            return None;
        }
    };
    if let Some(records) = records {
        let records = records.clone();
        view.record_into(move |p| records.send(Record::Published(p)));
    }
    let mut requests = None;
    if let Some(setup) = setup {
        match view.serve(setup.addr, setup.remote_control).await {
            Ok((serving, rx)) => {
                crate::outln!("live view: ws://{}", serving.addr);
                if !serving.internal.1 {
                    crate::errln!(
                        "warning: every port browsers refuse is in use: the live view's server listens on {}, which a web page could find and reach past the Origin check (docs/live.md, \"Who may connect\")",
                        serving.internal.0
                    );
                }
                if !serving.addr.ip().is_loopback() {
                    crate::errln!(
                        "warning: the live view is served beyond loopback, on {}: anyone who reaches it sees the flight{}",
                        serving.addr,
                        if serving.control {
                            ", and can steer it (--live-control): the protocol has no authentication"
                        } else {
                            "; goals and commands from it are refused (--live-control allows them)"
                        }
                    );
                }
                requests = Some(rx);
            }
            Err(e) => crate::errln!("warning: {e}: flying without the live view"),
        }
    }
    Some(LiveLink { view, requests })
}

impl LiveLink {
    /// The next request of a client; pending for ever when the view is not served.
    pub(crate) async fn next(&mut self) -> LiveRequest {
        match &mut self.requests {
            Some(rx) => match rx.recv().await {
                Some(r) => r,
                None => {
                    self.requests = None;
                    std::future::pending().await
                }
            },
            None => std::future::pending().await,
        }
    }
}

/// The next request of `live`'s clients, or never.
pub(crate) async fn next(live: &mut Option<LiveLink>) -> LiveRequest {
    match live {
        Some(l) => l.next().await,
        None => std::future::pending().await,
    }
}

/// The flight's command for a request, its drone named as in the fleet file.
pub(crate) fn command(request: &Request, names: &[String]) -> Result<OperatorCommand, String> {
    let drone = |name: &str| {
        names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("no drone named \"{name}\" in the fleet (it has {})", names.join(", ")))
    };
    Ok(match request {
        Request::Goal { drone: name, x, y } => {
            OperatorCommand::Goal { drone: drone(name)?, goal: rpf_planner::Vec2::new(*x, *y) }
        }
        Request::Land { drone: name } => OperatorCommand::Land { drone: drone(name)? },
        Request::LandAll => OperatorCommand::LandAll,
        Request::EmergencyStop => OperatorCommand::EmergencyStop,
        Request::HoldAll => OperatorCommand::HoldAll,
        Request::ResumeAll => OperatorCommand::ResumeAll,
    })
}

impl Station {
    /// A live client's request: the flight takes it or refuses it, and the client is told.
    pub(crate) fn on_request(&mut self, t: f64, request: rpf_live::LiveRequest) {
        let outcome = command(&request.request, &self.names)
            .and_then(|command| self.on_command(t, command, Some(&request.client)));
        if let Err(why) = &outcome {
            let text = format!("refused from {}: {why}", request.client);
            if let Some(r) = &self.records {
                r.send(Record::Event { t, kind: "operator", drone: None, text: text.clone() });
            }
            self.tell(t, rpf_live::LogLevel::Warning, &text);
        }
        request.answer(outcome);
    }

    /// An operator's command, from a live client or (`client` `None`) a recording: taken,
    /// recorded and its events logged, or refused with why. Landing all or an emergency
    /// stop counts as the operator's stop, as Ctrl-C does (exit code 130).
    pub(crate) fn on_command(
        &mut self,
        t: f64,
        command: rpf_station::OperatorCommand,
        client: Option<&str>,
    ) -> Result<String, String> {
        use rpf_station::OperatorCommand::{EmergencyStop, LandAll};
        if let Err(refused) = self.flight.command(t, command) {
            if client.is_none() {
                let text = format!("recorded command refused in the replay: {refused}");
                self.tell(t, rpf_live::LogLevel::Warning, &text);
            }
            return Err(refused.to_string());
        }
        if matches!(command, LandAll | EmergencyStop) {
            self.stops += 1;
        }
        // A replay's own recording keeps the commands too: it replays like the flight.
        if let Some(r) = &self.records {
            let client = client.unwrap_or("the recording replayed");
            r.send(Record::Command { t, command, client: client.to_owned() });
        }
        self.client = client.map(str::to_owned);
        self.pump();
        self.client = None;
        Ok(output::describe(&FlightEvent::Command(command), &self.names))
    }
}
