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
    let logs: f64 = fleet.on_radio(radio).map(|d| d.log_rate_hz + d.status_rate_hz).sum();
    with_drones(fleet, radio, fleet.on_radio(radio).count(), logs)
}

fn with_drones(fleet: &Fleet, radio: usize, n: usize, logs: f64) -> RadioLoad {
    let r = &fleet.radios[radio];
    let pose_packets = if r.pose_broadcast {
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
    let per_drone_logs = if on.is_empty() {
        crate::fleet::defaults::LOG_RATE_HZ + crate::fleet::defaults::STATUS_RATE_HZ
    } else {
        on.iter().map(|d| d.log_rate_hz + d.status_rate_hz).sum::<f64>() / on.len() as f64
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
