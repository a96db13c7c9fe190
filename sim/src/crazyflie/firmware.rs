//! The CRTP side of a simulated Crazyflie: decodes every packet with the codec, answers
//! the handshake, serves log blocks and params, and drives the [`SimCrazyflie`].
//!
//! Sans-IO: `handle_packet(now, bytes)` and `handle_timeout(now)` feed it, `poll_transmit`
//! returns the packets it sends and `poll_timeout` its next deadline (the next log sample).
//! The transports (in-memory loopback, UDP) only move bytes and keep time.
//!
//! The ports follow the drone's release ([`super::release`]): the supervisor port (9) only
//! from protocol 12, the platform port's arming and crash recovery (13 channel 0,
//! `platformservice.c`) and the localization port's emergency stop (6 channel 1 types 3 and
//! 4, `crtp_localization_service.c`) in every release, the version channel answering the
//! protocol version and the release tag (`versionCommandProcess`). A null packet (`0xFF`) is
//! never answered: port 15 channel 3 has no handler in the firmware. The log subsystem is
//! [`logging`].

mod logging;

use std::collections::{BTreeMap, VecDeque};
use std::time::Duration;

use super::{FirmwareCommand, SimCrazyflie};
use nalgebra::Vector3;

use super::toc::{
    LogSource, PARAM_TOC, log_toc, param_size, param_type, param_value, param_value_bytes, toc_id,
};
use rpf_link::codec::{
    CrtpSetpoint, Downlink, HighLevel, LogVariable, SupervisorCommand, TocItemName, Uplink, port,
};

/// CRTP protocol version of the default release (2026.08); each drone reports its own
/// release's ([`super::FirmwareRelease::protocol_version`]).
pub const PROTOCOL_VERSION: u8 = 12;
/// Log blocks the firmware holds at most (`LOG_MAX_BLOCKS`).
pub const MAX_LOG_BLOCKS: usize = 16;
/// Log variables over all blocks at most (`LOG_MAX_OPS`).
pub const MAX_LOG_VARIABLES: usize = 128;
/// Bytes of values in one log data packet: 30 minus block id and 3-byte timestamp.
const LOG_DATA_BYTES: usize = 26;
/// Downlink packets held before the oldest is dropped, like the firmware's CRTP TX queue.
const OUTBOX_CAPACITY: usize = 64;

const ENOENT: u8 = 2;
const E2BIG: u8 = 7;
const ENOMEM: u8 = 12;
const EEXIST: u8 = 17;
const EINVAL: u8 = 22;

struct LogBlock {
    variables: Vec<LogVariable>,
    period: Duration,
    next_due: Option<Duration>,
}

/// Counters of what the firmware received.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FirmwareCounters {
    /// Packets decoded and acted on.
    pub handled: u64,
    /// Packets decoded but ignored because a value in them was out of range: a NaN or an
    /// infinity in a setpoint, an external position or pose, a high-level command or a
    /// float param, or a negative high-level duration. Nothing of such a packet is applied.
    pub rejected: u64,
    /// Packets the codec refused (logged at debug level).
    pub undecodable: u64,
    /// Packets to a port this release does not serve (the supervisor port before protocol
    /// 12), dropped unanswered as the firmware's CRTP router drops them.
    pub unserved: u64,
    /// Downlink packets dropped because the outbox was full.
    pub outbox_overflow: u64,
}

/// A simulated Crazyflie behind its CRTP interface.
pub struct SimFirmware {
    drone: SimCrazyflie,
    radio_id: u8,
    /// The log TOC of the drone's release.
    log_toc: Vec<(&'static str, u8, LogSource)>,
    params: Vec<f64>,
    blocks: BTreeMap<u8, LogBlock>,
    log_memory_full: bool,
    outbox: VecDeque<Vec<u8>>,
    counters: FirmwareCounters,
}

impl SimFirmware {
    /// Wraps `drone`; `radio_id` is the last byte of its radio address, the id it picks
    /// out of packed external-pose broadcasts.
    pub fn new(drone: SimCrazyflie, radio_id: u8) -> Self {
        let log_toc = log_toc(drone.config().release);
        Self {
            drone,
            radio_id,
            log_toc,
            params: PARAM_TOC.iter().map(|e| e.2).collect(),
            blocks: BTreeMap::new(),
            log_memory_full: false,
            outbox: VecDeque::new(),
            counters: FirmwareCounters::default(),
        }
    }

    /// The simulated drone.
    pub fn drone(&self) -> &SimCrazyflie {
        &self.drone
    }

    /// The simulated drone, to reboot or inspect it.
    pub fn drone_mut(&mut self) -> &mut SimCrazyflie {
        &mut self.drone
    }

    /// With `full`, the log subsystem has no memory left: every block creation fails
    /// with `ENOMEM`, as when other clients hold the firmware's blocks (`rpf sim
    /// --no-telemetry`).
    pub fn set_log_memory_full(&mut self, full: bool) {
        self.log_memory_full = full;
    }

    /// What was received so far.
    pub fn counters(&self) -> FirmwareCounters {
        self.counters
    }

    /// The current value of a param by name.
    pub fn param(&self, name: &str) -> Option<f64> {
        PARAM_TOC.iter().position(|e| e.0 == name).map(|i| self.params[i])
    }

    /// One packet from the host, received at `now` (time since boot).
    pub fn handle_packet(&mut self, now: Duration, bytes: &[u8]) {
        self.handle_timeout(now);
        match Uplink::decode(bytes) {
            Ok(packet) => {
                let rejected = self.counters.rejected;
                self.act(now, packet);
                if self.counters.rejected == rejected {
                    self.counters.handled += 1;
                }
            }
            Err(error) => {
                self.counters.undecodable += 1;
                tracing::debug!(%error, ?bytes, "simulated Crazyflie ignores a packet");
            }
        }
    }

    /// Advances the drone to `now` and emits the log samples due by then.
    pub fn handle_timeout(&mut self, now: Duration) {
        loop {
            let due = self.blocks.iter().filter_map(|(id, b)| Some((b.next_due?, *id))).min();
            let Some((at, id)) = due.filter(|(at, _)| *at <= now) else { break };
            self.drone.advance(at);
            self.emit_log_sample(id, at);
        }
        self.drone.advance(now);
    }

    /// When `handle_timeout` next has work: the next log sample.
    pub fn poll_timeout(&self) -> Option<Duration> {
        self.blocks.values().filter_map(|b| b.next_due).min()
    }

    /// The next packet to send to the host.
    pub fn poll_transmit(&mut self) -> Option<Vec<u8>> {
        self.outbox.pop_front()
    }

    /// Ignores a decoded packet whose values the model must not turn into arithmetic:
    /// counted in [`FirmwareCounters::rejected`], logged as a warning the 1st, 10th, 100th…
    /// time (so a flood stays a few lines) and at debug level otherwise.
    fn reject(&mut self, what: &str, packet: &dyn std::fmt::Debug) {
        self.counters.rejected += 1;
        let n = self.counters.rejected;
        if is_power_of_ten(n) {
            tracing::warn!(?packet, rejected = n, "simulated Crazyflie ignores {what}");
        } else {
            tracing::debug!(?packet, rejected = n, "simulated Crazyflie ignores {what}");
        }
    }

    fn send(&mut self, packet: Downlink) {
        if self.outbox.len() >= OUTBOX_CAPACITY {
            self.outbox.pop_front();
            self.counters.outbox_overflow += 1;
        }
        let mut bytes = Vec::with_capacity(rpf_link::codec::MAX_PACKET);
        packet.encode(&mut bytes);
        self.outbox.push_back(bytes);
    }

    fn act(&mut self, now: Duration, packet: Uplink) {
        match packet {
            Uplink::Setpoint(setpoint) => self.setpoint(now, setpoint),
            Uplink::NotifySetpointsStop { .. } => {
                self.drone.handle(now, FirmwareCommand::NotifySetpointsStop);
            }
            Uplink::ExternalPosition { position_m } => {
                if !finite(&position_m) {
                    return self.reject("an external position with a non-finite value", &position_m);
                }
                self.drone.handle(now, FirmwareCommand::ExternalPosition(vector(position_m)));
            }
            Uplink::ExternalPose { position_m, quat_xyzw } => {
                // The model uses only the position, but a pose with a NaN attitude would
                // reach the real estimator whole: the packet is ignored whole.
                if !finite(&position_m) || !finite(&quat_xyzw) {
                    return self.reject("an external pose with a non-finite value", &(position_m, quat_xyzw));
                }
                self.drone.handle(now, FirmwareCommand::ExternalPosition(vector(position_m)));
            }
            Uplink::PackedPositions(items) => {
                if let Some(item) = items.iter().find(|i| i.id == self.radio_id) {
                    self.drone.handle(now, FirmwareCommand::ExternalPosition(vector(item.position_m)));
                }
            }
            Uplink::PackedPoses(items) => {
                if let Some(item) = items.iter().find(|i| i.id == self.radio_id) {
                    self.drone.handle(now, FirmwareCommand::ExternalPosition(vector(item.position_m)));
                }
            }
            Uplink::HighLevel(command) => self.high_level(now, command),
            Uplink::Supervisor(_) if !self.drone.config().release.has_supervisor_port() => {
                self.counters.unserved += 1;
                tracing::debug!(?packet, "simulated Crazyflie: no supervisor port before protocol 12");
            }
            Uplink::Supervisor(command) => self.supervisor(now, command),
            Uplink::LegacyEmergencyStop => {
                self.drone.handle(now, FirmwareCommand::EmergencyStop);
            }
            Uplink::LegacyEmergencyStopWatchdog => {
                self.drone.handle(now, FirmwareCommand::EmergencyStopKeepalive);
            }
            Uplink::PlatformArm { arm } => {
                // `platformCommandProcess` writes the answer over the request: `[0x01,
                // success]` (its size is 2, so the armed flag it also writes is cut off).
                let success = self.drone.handle(now, FirmwareCommand::Arm(arm));
                self.send(Downlink::PlatformEcho(platform_answer(0x01, success)));
            }
            Uplink::PlatformRecoverCrash => {
                let success = self.drone.handle(now, FirmwareCommand::RecoverCrash);
                self.send(Downlink::PlatformEcho(platform_answer(0x02, success)));
            }
            Uplink::GetProtocolVersion => {
                self.send(Downlink::ProtocolVersion(self.drone.config().release.protocol_version()))
            }
            Uplink::GetFirmwareVersion => {
                let tag = self.drone.config().release.tag();
                self.send(Downlink::FirmwareVersion(tag.try_into().unwrap_or_default()))
            }
            Uplink::LinkServiceSource => {
                self.send(Downlink::LinkServiceSource("Bitcraze Crazyflie".try_into().unwrap_or_default()))
            }
            Uplink::Echo(data) => self.send(Downlink::Echo(data)),
            // No handler for port 15 channel 3 in the firmware: never answered.
            Uplink::Null(_) => {}
            Uplink::TocInfo { port: p } => self.toc_info(p),
            Uplink::TocItem { port: p, id } => self.toc_item(p, id),
            Uplink::MemoryCount => self.send(Downlink::MemoryCount(0)),
            Uplink::LogControl(control) => self.log_control(now, control),
            Uplink::ParamRead { id } => self.param_read(id),
            Uplink::ParamWrite { id, value } => self.param_write(now, id, &value),
            other => ignore(&other),
        }
    }

    /// A streamed setpoint, in the model's units (radians, f64). A setpoint with a NaN or
    /// an infinity is rejected whole rather than handed to the dynamics.
    fn setpoint(&mut self, now: Duration, setpoint: CrtpSetpoint) {
        let command = match setpoint {
            CrtpSetpoint::Position { position_m, yaw_deg } => FirmwareCommand::Position {
                position: vector(position_m),
                yaw: f64::from(yaw_deg).to_radians(),
            },
            CrtpSetpoint::VelocityWorld { velocity_mps, yaw_rate_deg_s } => FirmwareCommand::Velocity {
                velocity: vector(velocity_mps),
                yaw_rate: f64::from(yaw_rate_deg_s).to_radians(),
            },
            CrtpSetpoint::Hover { vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m } => {
                FirmwareCommand::Hover {
                    velocity_body: [vx_body_mps.into(), vy_body_mps.into()],
                    yaw_rate: f64::from(yaw_rate_deg_s).to_radians(),
                    height: z_distance_m.into(),
                }
            }
            CrtpSetpoint::Stop => FirmwareCommand::StopSetpoint,
            other => return ignore(&other),
        };
        if !command.is_finite() {
            return self.reject("a setpoint with a non-finite value", &setpoint);
        }
        self.drone.handle(now, command);
    }

    /// Size and CRC of the log or param TOC; only the log's answer carries the block limits.
    fn toc_info(&mut self, p: u8) {
        let (count, id, log_limits) = if p == port::LOG {
            let id = toc_id(self.log_toc.iter().map(|e| (e.0, e.1)));
            (self.log_toc.len(), id, Some((MAX_LOG_BLOCKS as u8, MAX_LOG_VARIABLES as u8)))
        } else {
            (PARAM_TOC.len(), toc_id(PARAM_TOC.iter().map(|e| (e.0, e.1))), None)
        };
        self.send(Downlink::TocInfo { port: p, count: count as u16, crc: id, log_limits });
    }

    fn toc_item(&mut self, p: u8, id: u16) {
        let entry = if p == port::LOG {
            self.log_toc.get(usize::from(id)).map(|e| (e.0, e.1))
        } else {
            PARAM_TOC.get(usize::from(id)).map(|e| (e.0, e.1))
        };
        // The firmware answers an index past the end with nothing useful either.
        if let Some((name, item_type)) = entry
            && let Some(name) = TocItemName::parse(name)
        {
            self.send(Downlink::TocItem { port: p, id, item_type, name });
        }
    }

    /// A param read; an index past the TOC is answered with ENOENT and no value.
    fn param_read(&mut self, id: u16) {
        let reply = match PARAM_TOC.get(usize::from(id)) {
            Some(&(_, ty, _)) => Downlink::ParamValue {
                id,
                status: 0,
                value: param_value_bytes(ty, self.params[usize::from(id)]),
            },
            None => Downlink::ParamValue { id, status: ENOENT, value: heapless::Vec::new() },
        };
        self.send(reply);
    }

    fn high_level(&mut self, now: Duration, command: HighLevel) {
        let my_groups = self.param("hlCommander.groupmask").unwrap_or(0.0) as u8;
        let addressed = |g: u8| g == 0 || g & my_groups != 0;
        let (id, command) = match command {
            HighLevel::SetGroupMask { group_mask } => {
                if let Some(i) = PARAM_TOC.iter().position(|e| e.0 == "hlCommander.groupmask") {
                    self.params[i] = group_mask.into();
                }
                (0, None)
            }
            HighLevel::Stop { group_mask } => {
                (3, addressed(group_mask).then_some(FirmwareCommand::HighLevelStop))
            }
            HighLevel::Takeoff { group_mask, height_m, yaw_rad, use_current_yaw, duration_s } => (
                7,
                addressed(group_mask).then_some(FirmwareCommand::Takeoff {
                    height: height_m.into(),
                    yaw: (!use_current_yaw).then_some(yaw_rad.into()),
                    duration_s: duration_s.into(),
                }),
            ),
            HighLevel::Land { group_mask, height_m, yaw_rad, use_current_yaw, duration_s } => (
                8,
                addressed(group_mask).then_some(FirmwareCommand::Land {
                    height: height_m.into(),
                    yaw: (!use_current_yaw).then_some(yaw_rad.into()),
                    duration_s: duration_s.into(),
                }),
            ),
            HighLevel::GoTo { group_mask, relative, linear, position_m, yaw_rad, duration_s } => (
                12,
                addressed(group_mask).then_some(FirmwareCommand::GoTo {
                    position: vector(position_m),
                    yaw: yaw_rad.into(),
                    duration_s: duration_s.into(),
                    relative,
                    linear,
                }),
            ),
            other => return ignore(&other),
        };
        if let Some(c) = command
            && !high_level_values_ok(&c)
        {
            self.reject("a high-level command with a non-finite value or a negative duration", &c);
            // Answered like every high-level command, with EINVAL: nothing was planned.
            return self.send(Downlink::HighLevelAck { command: id, ret: EINVAL });
        }
        // The firmware answers every high-level command with its return code (0 when not
        // addressed: `isInGroup` false leaves the result 0).
        let ret = command.map_or(0, |c| self.drone.high_level_command(now, c));
        self.send(Downlink::HighLevelAck { command: id, ret });
    }

    fn supervisor(&mut self, now: Duration, command: SupervisorCommand) {
        match command {
            SupervisorCommand::Arm { arm } => {
                let success = self.drone.handle(now, FirmwareCommand::Arm(arm));
                let armed = self.drone.supervisor_bits() & rpf_link::codec::supervisor_bits::IS_ARMED != 0;
                self.send(Downlink::ArmAck { success, armed });
            }
            SupervisorCommand::RecoverCrash => {
                let success = self.drone.handle(now, FirmwareCommand::RecoverCrash);
                let recovered = self.drone.supervisor_bits() & 0x0080 == 0;
                self.send(Downlink::RecoverAck { success, recovered });
            }
            SupervisorCommand::EmergencyStop => {
                self.drone.handle(now, FirmwareCommand::EmergencyStop);
            }
            SupervisorCommand::EmergencyStopWatchdog => {
                self.drone.handle(now, FirmwareCommand::EmergencyStopKeepalive);
            }
            SupervisorCommand::GetStateBitfield => {
                self.send(Downlink::StateBitfield(self.drone.supervisor_bits()))
            }
            other => ignore(&other),
        }
    }

    fn param_write(&mut self, now: Duration, id: u16, value: &[u8]) {
        let Some(&(name, ty, _)) = PARAM_TOC.get(usize::from(id)) else {
            // Unknown id: the firmware answers nothing useful; crazyflie-lib checks the TOC first.
            return;
        };
        let i = usize::from(id);
        if ty & param_type::READ_ONLY == 0
            && value.len() == param_size(ty)
            && let Some(v) = param_value(ty, value)
        {
            if !v.is_finite() {
                // Only float params can carry one; the stored value stays and is echoed.
                self.reject("a param write with a non-finite value", &(name, v));
                self.send(Downlink::ParamWritten { id, value: param_value_bytes(ty, self.params[i]) });
                return;
            }
            self.params[i] = v;
            if name == "stabilizer.stop" {
                self.drone.handle(now, FirmwareCommand::StopParam(v != 0.0));
            }
            if name == "kalman.resetEstimation" && v != 0.0 {
                self.drone.reset_estimator(now);
            }
        }
        self.send(Downlink::ParamWritten { id, value: param_value_bytes(ty, self.params[i]) });
    }
}

/// A packet of a kind rpf-link's codec gained after this model was written (its packet
/// enums are non-exhaustive): ignored and logged, as the firmware ignores what it does not
/// serve. Every kind the codec knows today is handled above.
fn ignore(packet: &dyn std::fmt::Debug) {
    tracing::debug!(?packet, "simulated Crazyflie ignores a packet it does not model");
}

/// The high-level command's numbers are finite and its duration is not negative.
fn high_level_values_ok(command: &FirmwareCommand) -> bool {
    let duration_s = match *command {
        FirmwareCommand::Takeoff { duration_s, .. }
        | FirmwareCommand::Land { duration_s, .. }
        | FirmwareCommand::GoTo { duration_s, .. } => duration_s,
        _ => 0.0,
    };
    command.is_finite() && duration_s >= 0.0
}

/// A platform command's answer: the command byte, then the success flag written over the
/// request (`platformCommandProcess`, size 2).
fn platform_answer(command: u8, success: bool) -> heapless::Vec<u8, { rpf_link::codec::MAX_PAYLOAD }> {
    heapless::Vec::from_slice(&[command, u8::from(success)]).unwrap_or_default()
}

fn finite<const N: usize>(values: &[f32; N]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn is_power_of_ten(mut n: u64) -> bool {
    while n >= 10 && n.is_multiple_of(10) {
        n /= 10;
    }
    n == 1
}

fn vector(v: [f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0].into(), v[1].into(), v[2].into())
}

#[cfg(test)]
mod release_tests;
#[cfg(test)]
mod tests;
