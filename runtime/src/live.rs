//! The station loop's side of the live view (rpf-live): starting it, feeding it what the
//! flight did, and turning its clients' requests into the flight's operator commands.
//!
//! The view also runs unserved when the flight is recorded: its channels (`/scene`, …) are
//! the recording's too, so a recording opened in Foxglove looks like the live view.

use std::net::SocketAddr;

use rpf_live::{GoalRequest, Live, LiveRequest, Request};
use rpf_station::{Fleet, OperatorCommand};
use tokio::sync::mpsc;

use crate::Station;
use crate::output;
use crate::record::{RecordItem, RecordTx};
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
        view.record_into(move |p| records.send(RecordItem::Published(p)));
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

/// The flight's commands for a request, its drones named as in the fleet file: one, or a
/// batch's parts in order.
pub(crate) fn commands(request: &Request, names: &[String]) -> Result<Vec<OperatorCommand>, String> {
    let drone = |name: &str| {
        names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("no drone named \"{name}\" in the fleet (it has {})", names.join(", ")))
    };
    let xy = |g: &GoalRequest| rpf_planner::Vec2::new(g.x, g.y);
    Ok(vec![match request {
        Request::Goal(g) => OperatorCommand::Goal { drone: drone(&g.drone)?, goal: xy(g), z: g.z },
        Request::Goals(goals) => {
            let parts = goals.len();
            return goals
                .iter()
                .enumerate()
                .map(|(part, g)| {
                    Ok(OperatorCommand::BatchGoal {
                        drone: drone(&g.drone)?,
                        goal: xy(g),
                        z: g.z,
                        part,
                        parts,
                    })
                })
                .collect();
        }
        Request::Land { drone: name } => OperatorCommand::Land { drone: drone(name)? },
        Request::TakeOff { drone: name } => OperatorCommand::TakeOff { drone: drone(name)? },
        Request::StopDrone { drone: name } => OperatorCommand::StopDrone { drone: drone(name)? },
        Request::LandAll => OperatorCommand::LandAll,
        Request::EmergencyStop => OperatorCommand::EmergencyStop,
        Request::HoldAll => OperatorCommand::HoldAll,
        Request::ResumeAll => OperatorCommand::ResumeAll,
    }])
}

impl Station {
    /// A live client's request: the flight takes it or refuses it, and the client is told.
    pub(crate) fn on_request(&mut self, t: f64, request: rpf_live::LiveRequest) {
        let client = request.client.clone();
        let outcome = commands(&request.request, &self.names).and_then(|commands| {
            let Some((last, staged)) = commands.split_last() else {
                return Err("nothing was asked".to_owned());
            };
            // A batch's parts before the last are only staged: nothing is recorded or
            // changed unless the last carries the whole batch out.
            for part in staged {
                self.flight.command(t, *part).map_err(|e| e.to_string())?;
            }
            self.take(t, *last, staged, Some(&client))
        });
        if let Err(why) = &outcome {
            let text = format!("refused from {client}: {why}");
            if let Some(r) = &self.records {
                // Its own kind: the command it refused is not recorded (nothing changed),
                // so a replay has nothing to refuse and compares the flight's decisions only.
                r.send(RecordItem::Event { t, kind: "refused", drone: None, text: text.clone() });
            }
            self.tell(t, rpf_live::LogLevel::Warning, &text);
        }
        request.answer_at(t, outcome);
    }

    /// An operator's command, from a live client or (`client` `None`) a recording: taken,
    /// recorded and its events logged, or refused with why. Landing all or an emergency
    /// stop counts as the operator's stop, as Ctrl-C does (exit code 130): the flight's
    /// [`rpf_station::Flight::stopped_by_operator`].
    pub(crate) fn on_command(
        &mut self,
        t: f64,
        command: rpf_station::OperatorCommand,
        client: Option<&str>,
    ) -> Result<String, String> {
        self.take(t, command, &[], client)
    }

    /// [`Station::on_command`], after the batch parts `staged` the flight took: they are
    /// recorded before it, once it is taken, so a replay stages and carries out the batch
    /// as the flight did.
    fn take(
        &mut self,
        t: f64,
        command: rpf_station::OperatorCommand,
        staged: &[rpf_station::OperatorCommand],
        client: Option<&str>,
    ) -> Result<String, String> {
        use rpf_station::OperatorCommand::{BatchGoal, Goal};
        if let Err(refused) = self.flight.command(t, command) {
            if client.is_none() {
                let text = format!("recorded command refused in the replay: {refused}");
                self.tell(t, rpf_live::LogLevel::Warning, &text);
            }
            return Err(refused.to_string());
        }
        // A replay's own recording keeps the commands too: it replays like the flight.
        if let Some(r) = &self.records {
            let client = client.unwrap_or("the recording replayed");
            for command in staged.iter().chain([&command]) {
                r.send(RecordItem::Command { t, command: *command, client: client.to_owned() });
            }
        }
        self.client = client.map(str::to_owned);
        self.pump();
        self.client = None;
        let answers: Vec<String> = staged
            .iter()
            .chain([&command])
            .map(|c| match *c {
                // A batch's answer names each goal, as the flight's events do.
                BatchGoal { drone, goal, z, .. } => Goal { drone, goal, z },
                c => c,
            })
            .map(|c| output::describe(&FlightEvent::Command(c), &self.names))
            .collect();
        Ok(answers.join("; "))
    }
}
