//! Carrying out what the flight asks ([`rpf_station::Flight::poll_output`]): each output
//! goes where it is due (a radio's broadcast or a drone's link, the recording, the
//! operator), and nothing here decides what the flight does.

use rpf_link::codec::CrtpSetpoint;
use rpf_station::{Action, FlightEvent, FlightOutput, Forward, Via};

use crate::record::RecordItem;
use crate::{Station, output};

impl Station {
    /// Carries out everything the flight has asked since the last call.
    pub(crate) fn pump(&mut self) {
        while let Some(out) = self.flight.poll_output() {
            match out {
                FlightOutput::Forward(f) => self.forward(&f),
                FlightOutput::Setpoint { time, drone, action } => self.stream(time, drone, action),
                FlightOutput::Gains { time, drone, eta, lambda } => {
                    if let Some(r) = &self.records {
                        r.send(RecordItem::Gains { t: time, drone, eta, lambda });
                    }
                }
                FlightOutput::Command { drone, command } => {
                    if let Some(Some(d)) = self.drones.get(drone) {
                        let _ = d.commands.send(command);
                    }
                }
                FlightOutput::Event { time, event } => self.event(time, event),
            }
        }
        // A frame's broadcasts go as one set per radio.
        for radio in self.radios.iter_mut().flatten() {
            radio.flush();
        }
    }

    /// A pose for a drone's estimator, in its radio's broadcast or on its own link.
    fn forward(&mut self, f: &Forward) {
        match f.via {
            Via::Broadcast { radio } => {
                if let (Some(Some(r)), Some(id)) = (self.radios.get_mut(radio), self.ids.get(f.drone)) {
                    r.push(*id, f);
                }
            }
            Via::Unicast => {
                if let Some(Some(d)) = self.drones.get(f.drone) {
                    let (position_m, quat_xyzw) = rpf_station::pose_conversions::crtp_pose(f);
                    d.pose.send_replace(Some((position_m, quat_xyzw, self.received)));
                }
            }
        }
    }

    /// A setpoint for a drone's task to stream, recorded (and kept by a replay).
    fn stream(&mut self, t: f64, drone: usize, action: Action) {
        let (Some(s), Some(Some(d))) = (action.setpoint(), self.drones.get(drone)) else { return };
        let (position_m, yaw_deg) = rpf_station::pose_conversions::crtp_setpoint(s);
        d.setpoint.send_replace(Some(CrtpSetpoint::Position { position_m, yaw_deg }));
        if let Some(r) = &self.records {
            r.send(RecordItem::Setpoint { t, drone, action });
        }
        if self.keep_setpoints {
            self.setpoints.push((t, drone, action));
        }
    }

    /// An event: recorded and kept as the flight files it, told as it words it.
    fn event(&mut self, t: f64, event: FlightEvent) {
        let (kind, drone) = event.kind();
        if let (FlightEvent::Phase { drone, phase }, Some(r)) = (event, &self.records) {
            r.send(RecordItem::Phase { t, drone, phase });
        }
        let mut text = output::describe(&event, &self.names);
        if let (FlightEvent::Command(_), Some(client)) = (&event, &self.client) {
            text = format!("{text} (from {client})");
        }
        if event.logged() {
            if let Some(r) = &self.records {
                r.send(RecordItem::Event { t, kind, drone, text: text.clone() });
            }
            if self.keep_setpoints {
                let drone = drone.and_then(|d| self.names.get(d).cloned());
                self.events.push(rpf_record::RecordedEvent {
                    t,
                    kind: kind.to_owned(),
                    drone,
                    text: text.clone(),
                });
            }
        }
        if event.told() {
            let level = if event.warning() { rpf_live::LogLevel::Warning } else { rpf_live::LogLevel::Info };
            self.tell(t, level, &text);
        }
    }
}
