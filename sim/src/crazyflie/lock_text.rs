//! Why a simulated firmware locked, in the operator's words: `rpf sim` says it after a dry
//! run and `rpf sim --serve` after serving (a real flight only learns it from telemetry).

use super::LockReason;

impl LockReason {
    /// What locked the drone, for the operator ("its setpoint watchdog cut the motors …").
    pub fn explanation(self) -> &'static str {
        match self {
            LockReason::SetpointTimeout => {
                "its setpoint watchdog cut the motors (no setpoint for 2 s in flight)"
            }
            LockReason::EmergencyStop => "an emergency stop",
            LockReason::EmergencyStopWatchdog => "its emergency-stop keepalive stopped",
            LockReason::FreeFall => {
                "its supervisor let it free-fall (tumbled while levelling out, or disarmed in flight before 2025.02)"
            }
        }
    }
}
