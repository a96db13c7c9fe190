//! A session and its frames in words, one line each: what `rpf mocap listen` and `record`
//! print, so a probe and a recording describe a stream the same way.

use std::fmt;

use crate::{NatNetSession, PoseFrame};

impl NatNetSession {
    /// The server as its SERVERINFO describes it: application, versions, clock, transport.
    pub fn describe_server(&self) -> String {
        let Some(info) = self.server_info() else { return "server: (no SERVERINFO)".into() };
        let c = &info.connection;
        let transport = if c.multicast {
            format!("multicast {}:{}", info.multicast_group(), c.data_port)
        } else {
            format!("unicast, data port {}", c.data_port)
        };
        format!(
            "server: {} {}, NatNet {}, clock {} Hz, {transport}",
            info.application_name, info.server_version, info.protocol_version, info.high_res_clock_frequency
        )
    }

    /// The rigid bodies MODELDEF named, by streaming id.
    pub fn describe_bodies(&self) -> String {
        let mut names: Vec<_> = self.names().iter().map(|(id, n)| (*id, n.clone())).collect();
        names.sort();
        let list: Vec<String> = names.iter().map(|(id, n)| format!("{n} ({id})")).collect();
        format!("bodies: {}", if list.is_empty() { "none".into() } else { list.join(", ") })
    }

    /// The frames received, missed and dropped so far, and why they were dropped.
    pub fn describe_counts(&self) -> String {
        let s = self.stats();
        let c = self.counters();
        let rate = s.receive_rate().map_or_else(|| "-".into(), |r| format!("{r:.1} Hz"));
        let resyncs = if c.resyncs == 0 { String::new() } else { format!(", {} resyncs", c.resyncs) };
        format!(
            "{} frames, {} missing ({:.1} %), {rate}; {} duplicate and {} older frames dropped{resyncs}; \
             {} foreign, {} off-path and {} undecodable datagrams dropped",
            s.frames,
            s.gap_frames,
            100.0 * s.loss_ratio(),
            c.duplicates,
            c.older,
            c.foreign,
            c.untrusted,
            c.decode_errors
        )
    }
}

/// One line: frame number, Motive's time, latency, and each body's Z-up position (or
/// `lost`).
impl fmt::Display for PoseFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let latency = self.server_latency.map_or_else(|| "-".into(), |l| format!("{:.2} ms", l * 1e3));
        write!(f, "frame {} t {:.4} s latency {latency} | ", self.frame_number, self.timestamp)?;
        for (i, b) in self.bodies.iter().enumerate() {
            let sep = if i == 0 { "" } else { " | " };
            let name = b.name.as_deref().map_or_else(|| format!("#{}", b.id), str::to_string);
            if b.valid {
                let [x, y, z] = b.position;
                write!(f, "{sep}{name} {x:.4} {y:.4} {z:.4}")?;
            } else {
                write!(f, "{sep}{name} lost")?;
            }
        }
        Ok(())
    }
}
