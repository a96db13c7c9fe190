//! What a drone task puts on the link and reads from it, in the station's and the
//! recording's terms: pure conversions.

use rpf_link::codec::{HighLevel, SupervisorCommand, Uplink};
use rpf_link::session::{DroneCommand, SessionAction};
use rpf_link::stop::StopMeans;
use rpf_station::{DroneStatus, SupervisorState, Vec3};

/// The packet a session action sends, as the recording keeps it (the bytes crazyflie-lib
/// puts on the link for the same call).
pub(super) fn uplink_of(action: &SessionAction) -> Uplink {
    match *action {
        SessionAction::NotifySetpointStop => Uplink::NotifySetpointsStop { remain_valid_ms: 0 },
        SessionAction::Keepalive => Uplink::Supervisor(SupervisorCommand::EmergencyStopWatchdog),
        SessionAction::Stop(StopMeans::SupervisorPort) => {
            Uplink::Supervisor(SupervisorCommand::EmergencyStop)
        }
        SessionAction::Stop(StopMeans::LocalizationPort) => Uplink::LegacyEmergencyStop,
        // A param write: its bytes depend on the drone's TOC, so the recording keeps the
        // localization port's stop of the same meaning.
        SessionAction::Stop(StopMeans::Param) => Uplink::LegacyEmergencyStop,
        SessionAction::Command(command) => match command {
            DroneCommand::Setpoint(s) => Uplink::Setpoint(s),
            DroneCommand::TakeOff { height_m, duration } => Uplink::HighLevel(HighLevel::Takeoff {
                group_mask: 0,
                height_m,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::Land { height_m, duration } => Uplink::HighLevel(HighLevel::Land {
                group_mask: 0,
                height_m,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::GoTo { position_m, yaw_rad, duration } => Uplink::HighLevel(HighLevel::GoTo {
                group_mask: 0,
                relative: false,
                linear: false,
                position_m,
                yaw_rad,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::Arm(arm) => Uplink::Supervisor(SupervisorCommand::Arm { arm }),
            DroneCommand::EmergencyStop => Uplink::Supervisor(SupervisorCommand::EmergencyStop),
        },
    }
}

/// A link telemetry sample as the station reads it.
pub(super) fn status(s: &rpf_link::Telemetry) -> DroneStatus {
    let supervisor = s.supervisor();
    let [x, y, z] = s.estimate_m.map(f64::from);
    DroneStatus {
        battery_v: f64::from(s.battery_v),
        estimate: Vec3::new(x, y, z),
        position_variance_m2: s.position_variance_m2.map(f64::from),
        supervisor: SupervisorState {
            can_be_armed: supervisor.can_be_armed,
            armed: supervisor.armed,
            can_fly: supervisor.can_fly,
            flying: supervisor.flying,
            tumbled: supervisor.tumbled,
            locked: supervisor.locked,
            crashed: supervisor.crashed,
            high_level_active: supervisor.high_level_active,
        },
    }
}
