//! The dry run's faults on the drones `rpf sim --serve` serves ([`crate::standalone_lab`]): the
//! firmware and supervisor faults they boot with, and the link pauses scheduled from the
//! start of serving. The station-less lab takes the same flags as the dry run.

use std::sync::Arc;
use std::time::Duration;

use crate::crazyflie::SupervisorFault;
use crate::standalone_lab::ServedDrone;
use crate::udp::UdpServer;

use super::Faults;

impl Faults {
    /// Drone `name`, standing at `start` and answering to `radio_id`, as served with these
    /// faults: its firmware (`--firmware`, the last entry for it winning) and the
    /// supervisor fault a flag gives it (the last of tumbled, locked, crashed, ignores the
    /// emergency stop, ignores its packets), as the dry run's drone would boot.
    pub fn served_drone(&self, name: &str, start: [f64; 2], radio_id: u8) -> ServedDrone {
        let mut served = ServedDrone::new(start, radio_id);
        if let Some((_, build)) =
            self.firmware.iter().rev().find(|(n, _)| n.as_deref().is_none_or(|n| n == name))
        {
            served.firmware = *build;
        }
        for (list, fault) in [
            (&self.tumbled, SupervisorFault::Tumbled),
            (&self.locked, SupervisorFault::Locked),
            (&self.crashed, SupervisorFault::Crashed),
            (&self.ignores_estop, SupervisorFault::IgnoresEmergencyStop),
            (&self.ignores_estop_packets, SupervisorFault::IgnoresEmergencyStopPackets),
        ] {
            if list.iter().any(|n| n == name) {
                served.fault = Some(fault);
            }
        }
        served
    }

    /// Schedules the link pauses on `server`'s drones, named `names` in serving order, at
    /// times from now (the start of serving): each paused drone's datagrams are dropped
    /// both ways while its firmware flies on. A pause naming no served drone pauses none.
    /// Must be called within a tokio runtime; the pauses are cancelled when the returned
    /// value is dropped.
    pub fn pause_served_links(&self, server: &Arc<UdpServer>, names: &[&str]) -> LinkPauses {
        let mut tasks = Vec::new();
        for (name, at, seconds) in &self.link_pauses {
            let paused: Vec<usize> = match name {
                Some(name) => names.iter().position(|n| n == name).into_iter().collect(),
                None => (0..names.len()).collect(),
            };
            let (server, at) =
                (Arc::clone(server), Duration::try_from_secs_f64(*at).unwrap_or(Duration::MAX));
            let pause = Duration::try_from_secs_f64(*seconds).unwrap_or(Duration::MAX);
            tasks.push(tokio::spawn(async move {
                tokio::time::sleep(at).await;
                for n in paused {
                    server.stall(n, pause);
                }
            }));
        }
        LinkPauses(tasks)
    }
}

/// The link pauses [`Faults::pause_served_links`] scheduled: aborted when dropped.
#[must_use = "the pauses are cancelled when this is dropped"]
pub struct LinkPauses(Vec<tokio::task::JoinHandle<()>>);

impl Drop for LinkPauses {
    fn drop(&mut self) {
        for t in &self.0 {
            t.abort();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crazyflie::FirmwareBuild;

    #[test]
    fn a_served_drone_boots_with_its_own_faults_the_last_flag_winning() {
        let build = |text: &str| text.parse::<FirmwareBuild>().unwrap();
        let faults = Faults {
            firmware: vec![(None, build("2025.02")), (Some("cf2".into()), build("2024.10"))],
            tumbled: vec!["cf1".into()],
            ignores_estop: vec!["cf1".into()],
            locked: vec!["cf3".into()],
            ..Faults::default()
        };
        let cf1 = faults.served_drone("cf1", [1.0, 2.0], 7);
        assert_eq!((cf1.start, cf1.radio_id), ([1.0, 2.0], 7));
        assert_eq!(cf1.firmware, build("2025.02"));
        assert_eq!(cf1.fault, Some(SupervisorFault::IgnoresEmergencyStop));
        let cf2 = faults.served_drone("cf2", [0.0, 0.0], 2);
        assert_eq!((cf2.firmware, cf2.fault), (build("2024.10"), None));
        assert_eq!(faults.served_drone("cf3", [0.0, 0.0], 3).fault, Some(SupervisorFault::Locked));
        let stock = Faults::default().served_drone("cf1", [0.0, 0.0], 1);
        assert_eq!(stock, ServedDrone::new([0.0, 0.0], 1));
    }
}
