//! The radio budget: how many packets per second a Crazyradio must send for the drones on it.
//!
//! A Crazyradio PA is serviced in 1 ms USB intervals, so it moves about 1000 packets a second
//! (Bitcraze, 2016; crtp.md §12), and field reports put trouble at 7–10 drones per radio
//! when traffic is not packed (crazyswarm2#868, #668). For N enabled drones on one radio:
//!
//! ```text
//! poses     = ⌈N / k⌉ · f_pose   packed broadcast, k = 4 positions or 2 poses per packet
//!           = N · f_pose         unicast (one external-pose packet per drone)
//! setpoints = N · f_plan         one position setpoint per drone per planner tick
//! logs      = Σ (f_log + f_status) over the drones: each log packet the drone sends rides on
//!                                an ack, so the radio sends one packet to fetch it
//! total     = poses + setpoints + logs  ≤  budget
//! ```
//!
//! With `[mocap] source = "onboard"` no pose is forwarded (`poses` = 0) and each drone's
//! pose log block adds its rate, `[mocap] rate_hz`, to `logs`.
//!
//! Not counted: acks' retries and the high-level commands (takeoff, land), which are brief.

use crate::fleet::Fleet;

/// Drones per packed external-position broadcast (`<Bhhh` × 4 = 28 bytes, crtp.md §4).
pub const POSITIONS_PER_PACKET: usize = 4;
/// Drones per packed external-pose broadcast (`<B` + `<BhhhI` × 2 = 23 bytes, crtp.md §4).
pub const POSES_PER_PACKET: usize = 2;

/// The packets per second one radio sends, by kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadioLoad {
    /// Enabled drones on the radio.
    pub drones: usize,
    /// External poses, packets/s.
    pub poses: f64,
    /// Position setpoints, packets/s.
    pub setpoints: f64,
    /// Log fetches, packets/s.
    pub logs: f64,
    /// The radio's budget, packets/s.
    pub budget: f64,
}

impl RadioLoad {
    /// Everything the radio sends, packets/s.
    pub fn total(&self) -> f64 {
        self.poses + self.setpoints + self.logs
    }
}

/// The load of radio `radio` (an index into [`Fleet::radios`]).
pub fn load(fleet: &Fleet, radio: usize) -> RadioLoad {
    let logs: f64 = fleet.on_radio(radio).map(|d| log_rate_hz(fleet, d)).sum();
    with_drones(fleet, radio, fleet.on_radio(radio).count(), logs)
}

/// The log packets per second one drone sends: its state and status blocks, and its pose
/// block when it positions itself.
fn log_rate_hz(fleet: &Fleet, d: &crate::fleet::Drone) -> f64 {
    let pose = if fleet.mocap.onboard() { fleet.mocap.rate_hz } else { 0.0 };
    d.log_rate_hz + d.status_rate_hz + pose
}

fn with_drones(fleet: &Fleet, radio: usize, n: usize, logs: f64) -> RadioLoad {
    let r = &fleet.radios[radio];
    let pose_packets = if fleet.mocap.onboard() {
        0
    } else if r.pose_broadcast {
        let per = if r.pose_orientation { POSES_PER_PACKET } else { POSITIONS_PER_PACKET };
        n.div_ceil(per)
    } else {
        n
    };
    RadioLoad {
        drones: n,
        poses: pose_packets as f64 * r.pose_rate_hz,
        setpoints: n as f64 * fleet.planner.rate_hz,
        logs,
        budget: r.budget,
    }
}

/// How many drones like the ones on radio `radio` (their mean log rates) it can carry.
pub fn drones_that_fit(fleet: &Fleet, radio: usize) -> usize {
    let on: Vec<_> = fleet.on_radio(radio).collect();
    let pose_logs = if fleet.mocap.onboard() { fleet.mocap.rate_hz } else { 0.0 };
    let per_drone_logs = if on.is_empty() {
        crate::fleet::defaults::LOG_RATE_HZ + crate::fleet::defaults::STATUS_RATE_HZ + pose_logs
    } else {
        on.iter().map(|d| log_rate_hz(fleet, d)).sum::<f64>() / on.len() as f64
    };
    let mut n = 0;
    // Bounded: 10 000 drones is past any radio's budget at any valid rate.
    while n < 10_000 {
        let next = with_drones(fleet, radio, n + 1, per_drone_logs * (n + 1) as f64);
        if next.total() > next.budget {
            break;
        }
        n += 1;
    }
    n
}

#[cfg(test)]
mod tests {
    use crate::check_str;
    use crate::testkit::BASE;

    #[test]
    fn a_fleet_positioned_on_board_sends_no_poses_and_fetches_its_pose_logs() {
        let natnet = check_str(BASE, "t.toml").fleet.unwrap();
        let text = BASE.replacen("server = \"192.168.1.10\"", "source = \"onboard\"\nrate_hz = 40", 1);
        let checked = check_str(&text, "t.toml");
        let onboard = checked.fleet.unwrap();
        let (before, after) = (super::load(&natnet, 0), super::load(&onboard, 0));
        assert!(before.poses > 0.0);
        assert_eq!(after.poses, 0.0);
        assert_eq!(after.setpoints, before.setpoints);
        assert_eq!(after.logs, before.logs + 40.0 * after.drones as f64);
        assert!(super::drones_that_fit(&onboard, 0) < super::drones_that_fit(&natnet, 0));
    }
}
