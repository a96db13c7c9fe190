//! `/station/commands`: the operator's accepted commands (the live view's goals and
//! services), at the station time the flight took them, so that `rpf replay` gives a
//! steered flight the same commands at the same instants and reproduces its setpoints.

use serde::{Deserialize, Serialize};

use rpf_planner::Vec2;
use rpf_station::OperatorCommand;
use rpf_station::duration::MAX_SECONDS;

use super::ChannelDef;

/// The operator's accepted commands (JSON, schema `rpf.station.Command`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/commands", "rpf.station.Command", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Command","type":"object","properties":{
"t":{"type":"number","description":"station time the flight took it, s"},
"command":{"type":"string","enum":["goal","batch_goal","land","take_off","stop_drone","land_all","emergency_stop","hold_all","resume_all"]},
"drone":{"type":["integer","null"],"description":"index in the fleet file (goal, batch_goal, land, take_off, stop_drone)"},
"name":{"type":["string","null"],"description":"drone name (goal, land)"},
"x":{"type":["number","null"],"description":"goal, m"},"y":{"type":["number","null"],"description":"goal, m"},
"z":{"type":["number","null"],"description":"the goal's leg height, m (none: the height flown)"},
"part":{"type":["integer","null"],"description":"batch_goal: this part, from 0"},"parts":{"type":["integer","null"],"description":"batch_goal: how many"},
"client":{"type":"string","description":"who sent it"}}}"#;

/// A command as the recording holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedCommand {
    /// Station time the flight took it, s.
    pub t: f64,
    /// The command.
    pub command: OperatorCommand,
    /// Who sent it.
    pub client: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Goal,
    BatchGoal,
    Land,
    TakeOff,
    StopDrone,
    LandAll,
    EmergencyStop,
    HoldAll,
    ResumeAll,
}

#[derive(Serialize, Deserialize)]
pub(crate) struct CommandJson {
    t: f64,
    command: Kind,
    drone: Option<usize>,
    name: Option<String>,
    x: Option<f64>,
    y: Option<f64>,
    #[serde(default)]
    z: Option<f64>,
    #[serde(default)]
    part: Option<usize>,
    #[serde(default)]
    parts: Option<usize>,
    client: String,
}

impl CommandJson {
    pub(crate) fn new(t: f64, command: &OperatorCommand, names: &[String], client: &str) -> Self {
        let (mut z, mut batch) = (None, None);
        let (kind, drone, goal) = match *command {
            OperatorCommand::Goal { drone, goal, z: height } => {
                z = height;
                (Kind::Goal, Some(drone), Some(goal))
            }
            OperatorCommand::BatchGoal { drone, goal, z: height, part, parts } => {
                (z, batch) = (height, Some((part, parts)));
                (Kind::BatchGoal, Some(drone), Some(goal))
            }
            OperatorCommand::Land { drone } => (Kind::Land, Some(drone), None),
            OperatorCommand::TakeOff { drone } => (Kind::TakeOff, Some(drone), None),
            OperatorCommand::StopDrone { drone } => (Kind::StopDrone, Some(drone), None),
            OperatorCommand::LandAll => (Kind::LandAll, None, None),
            OperatorCommand::EmergencyStop => (Kind::EmergencyStop, None, None),
            OperatorCommand::HoldAll => (Kind::HoldAll, None, None),
            OperatorCommand::ResumeAll => (Kind::ResumeAll, None, None),
        };
        CommandJson {
            t,
            command: kind,
            drone,
            name: drone.and_then(|d| names.get(d).cloned()),
            x: goal.map(|g| g.x),
            y: goal.map(|g| g.y),
            z,
            part: batch.map(|b| b.0),
            parts: batch.map(|b| b.1),
            client: client.to_owned(),
        }
    }

    /// The command back, or what is wrong with it (`after`: the station time of the one
    /// before, which it may not precede).
    pub(crate) fn command(self, after: f64) -> Result<RecordedCommand, (&'static str, f64, String)> {
        let t = self.t;
        if !(after..=MAX_SECONDS).contains(&t) {
            return Err((
                "t",
                t,
                format!("a station time from {after} (the command before) to {MAX_SECONDS} s"),
            ));
        }
        let drone = || self.drone.ok_or(("drone", f64::NAN, "a drone index".to_owned()));
        let finite = |field, v: Option<f64>| {
            v.filter(|v| v.is_finite()).ok_or((field, v.unwrap_or(f64::NAN), "a finite goal, m".to_owned()))
        };
        let z = match self.z {
            Some(z) => Some(finite("z", Some(z))?),
            None => None,
        };
        let command = match self.command {
            Kind::Goal => {
                let goal = Vec2::new(finite("x", self.x)?, finite("y", self.y)?);
                OperatorCommand::Goal { drone: drone()?, goal, z }
            }
            Kind::BatchGoal => {
                let goal = Vec2::new(finite("x", self.x)?, finite("y", self.y)?);
                let parts = self.parts.ok_or(("parts", f64::NAN, "the batch's size".to_owned()))?;
                let part = self.part.filter(|p| *p < parts).ok_or((
                    "part",
                    f64::NAN,
                    format!("a part of the batch, below {parts}"),
                ))?;
                OperatorCommand::BatchGoal { drone: drone()?, goal, z, part, parts }
            }
            Kind::Land => OperatorCommand::Land { drone: drone()? },
            Kind::TakeOff => OperatorCommand::TakeOff { drone: drone()? },
            Kind::StopDrone => OperatorCommand::StopDrone { drone: drone()? },
            Kind::LandAll => OperatorCommand::LandAll,
            Kind::EmergencyStop => OperatorCommand::EmergencyStop,
            Kind::HoldAll => OperatorCommand::HoldAll,
            Kind::ResumeAll => OperatorCommand::ResumeAll,
        };
        Ok(RecordedCommand { t, command, client: self.client })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(json: &str, after: f64) -> Result<RecordedCommand, (&'static str, f64, String)> {
        serde_json::from_str::<CommandJson>(json).unwrap().command(after)
    }

    #[test]
    fn every_command_reads_back_as_written() {
        let names = ["cf1".to_owned(), "cf2".to_owned()];
        let commands = [
            OperatorCommand::Goal { drone: 1, goal: Vec2::new(0.25, -1.5), z: None },
            OperatorCommand::Goal { drone: 1, goal: Vec2::new(0.25, -1.5), z: Some(1.25) },
            OperatorCommand::BatchGoal { drone: 0, goal: Vec2::new(1.0, 0.0), z: None, part: 0, parts: 2 },
            OperatorCommand::BatchGoal {
                drone: 1,
                goal: Vec2::new(-1.0, 0.0),
                z: Some(0.8),
                part: 1,
                parts: 2,
            },
            OperatorCommand::Land { drone: 0 },
            OperatorCommand::TakeOff { drone: 0 },
            OperatorCommand::StopDrone { drone: 1 },
            OperatorCommand::LandAll,
            OperatorCommand::EmergencyStop,
            OperatorCommand::HoldAll,
            OperatorCommand::ResumeAll,
        ];
        for (k, command) in commands.into_iter().enumerate() {
            let t = k as f64;
            let json = serde_json::to_string(&CommandJson::new(t, &command, &names, "client 2")).unwrap();
            let back = read(&json, 0.0).unwrap();
            assert_eq!(back, RecordedCommand { t, command, client: "client 2".into() }, "{json}");
        }
    }

    #[test]
    fn a_command_out_of_order_or_without_its_goal_is_refused_by_field() {
        let goal = r#"{"t":2,"command":"goal","drone":0,"name":"cf1","x":1,"y":null,"client":"c"}"#;
        assert_eq!(read(goal, 0.0).unwrap_err().0, "y");
        let land = r#"{"t":2,"command":"land","drone":null,"name":null,"x":null,"y":null,"client":"c"}"#;
        assert_eq!(read(land, 0.0).unwrap_err().0, "drone");
        let early = r#"{"t":1,"command":"hold_all","drone":null,"name":null,"x":null,"y":null,"client":"c"}"#;
        let (field, value, expected) = read(early, 1.5).unwrap_err();
        assert_eq!((field, value), ("t", 1.0));
        assert!(expected.contains("from 1.5"), "{expected}");
        let late = early.replace("\"t\":1", "\"t\":1e300");
        assert_eq!(read(&late, 0.0).unwrap_err().0, "t");
    }
}
