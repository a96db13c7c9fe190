//! Packets a ground station sends to a Crazyflie.

use super::commands::{
    CrtpSetpoint, HighLevel, LogControl, LogVariable, PackedPose, PackedPosition, SupervisorCommand,
};
use super::{DecodeError, MAX_PAYLOAD, Reader, header, is_null, open, port, put_f32s, quat, to_mm};

mod payloads;
use payloads::{
    decode_high_level, decode_log_control, decode_packed_poses, decode_packed_positions, decode_setpoint,
};

/// One packet from the ground station to a Crazyflie.
///
/// Positions are metres in the world frame, quaternions `[x, y, z, w]` (the wire order);
/// a field whose unit is not SI says so in its name.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Uplink {
    /// A streamed setpoint (port 7 channel 0).
    Setpoint(CrtpSetpoint),
    /// Hands control back from streamed setpoints to the high-level commander (port 7
    /// channel 1). The firmware ignores the validity, which is kept for wire compatibility.
    NotifySetpointsStop {
        /// How long the last setpoint should stay valid, ms (ignored by the firmware).
        remain_valid_ms: u32,
    },
    /// External position from motion capture (port 6 channel 0).
    ExternalPosition {
        /// Position, m.
        position_m: [f32; 3],
    },
    /// External pose from motion capture (port 6 channel 1, type 8).
    ExternalPose {
        /// Position, m.
        position_m: [f32; 3],
        /// Attitude `[x, y, z, w]`.
        quat_xyzw: [f32; 4],
    },
    /// Up to four positions for several drones in one broadcast (port 6 channel 2).
    PackedPositions(heapless::Vec<PackedPosition, 4>),
    /// Up to two poses for several drones in one broadcast (port 6 channel 1, type 9).
    PackedPoses(heapless::Vec<PackedPose, 2>),
    /// A high-level commander command (port 8).
    HighLevel(HighLevel),
    /// A supervisor command or query (port 9).
    Supervisor(SupervisorCommand),
    /// Asks for the CRTP protocol version (port 13 channel 1, `[0x00]`).
    GetProtocolVersion,
    /// Asks for the firmware's release tag (port 13 channel 1, `[0x01]`), e.g. `2025.09`.
    GetFirmwareVersion,
    /// Arming through the platform port (port 13 channel 0, `[0x01, arm]`): the only way to
    /// arm on releases before protocol 12, which have no supervisor port. The firmware
    /// echoes the packet (`platformserviceHandler`).
    PlatformArm {
        /// Arm (true) or disarm.
        arm: bool,
    },
    /// Crash recovery through the platform port (port 13 channel 0, `[0x02]`).
    PlatformRecoverCrash,
    /// The localization port's emergency stop (port 6 channel 1, type 3): every release
    /// has it; from protocol 12 on it is deprecated in favour of the supervisor port's.
    LegacyEmergencyStop,
    /// The localization port's emergency-stop watchdog keepalive (port 6 channel 1, type 4).
    LegacyEmergencyStopWatchdog,
    /// Asks the link service who answers (port 15 channel 1, `[0x00]`); cflib sends it first.
    LinkServiceSource,
    /// Link-service echo (port 15 channel 0): the drone sends the payload back
    /// (crazyflie-lib's latency measurement).
    Echo(heapless::Vec<u8, MAX_PAYLOAD>),
    /// A null packet (header `0xFF`): an empty poll, a scan probe or a radio side command.
    Null(heapless::Vec<u8, MAX_PAYLOAD>),
    /// Asks for the size and CRC of the log (port 5) or param (port 2) table of contents.
    TocInfo {
        /// [`port::LOG`] or [`port::PARAM`].
        port: u8,
    },
    /// Asks for one entry of a table of contents.
    TocItem {
        /// [`port::LOG`] or [`port::PARAM`].
        port: u8,
        /// Entry index.
        id: u16,
    },
    /// Asks how many memories the drone has (port 4 channel 0, `[0x01]`).
    MemoryCount,
    /// Log block control (port 5 channel 1).
    LogControl(LogControl),
    /// Reads a parameter (port 2 channel 1).
    ParamRead {
        /// Param TOC index.
        id: u16,
    },
    /// Writes a parameter (port 2 channel 2); the value is little-endian in the param's type.
    ParamWrite {
        /// Param TOC index.
        id: u16,
        /// Value bytes (1 to 8).
        value: heapless::Vec<u8, 8>,
    },
}

const CH_SETPOINT: u8 = 0;
const CH_META: u8 = 1;
const CH_EXT_POSITION: u8 = 0;
const CH_LOC_GENERIC: u8 = 1;
const CH_EXT_POSITION_PACKED: u8 = 2;
const LOC_EMERGENCY_STOP: u8 = 3;
const LOC_EMERGENCY_STOP_WATCHDOG: u8 = 4;
const LOC_EXT_POSE: u8 = 8;
const LOC_EXT_POSE_PACKED: u8 = 9;
const PLATFORM_ARM: u8 = 0x01;
const PLATFORM_RECOVER_CRASH: u8 = 0x02;
const TOC_GET_ITEM: u8 = 2;
const TOC_INFO: u8 = 3;

impl Uplink {
    /// Appends header and payload to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Uplink::Setpoint(s) => encode_setpoint(s, out),
            Uplink::NotifySetpointsStop { remain_valid_ms } => {
                out.extend_from_slice(&[header(port::COMMANDER_GENERIC, CH_META), 0]);
                out.extend_from_slice(&remain_valid_ms.to_le_bytes());
            }
            Uplink::ExternalPosition { position_m } => {
                out.push(header(port::LOCALIZATION, CH_EXT_POSITION));
                put_f32s(out, position_m);
            }
            Uplink::ExternalPose { position_m, quat_xyzw } => {
                out.extend_from_slice(&[header(port::LOCALIZATION, CH_LOC_GENERIC), LOC_EXT_POSE]);
                put_f32s(out, position_m);
                put_f32s(out, quat_xyzw);
            }
            Uplink::PackedPositions(items) => encode_packed_positions(items, out),
            Uplink::PackedPoses(items) => encode_packed_poses(items, out),
            Uplink::HighLevel(hl) => encode_high_level(hl, out),
            Uplink::Supervisor(cmd) => encode_supervisor(cmd, out),
            Uplink::GetProtocolVersion => out.extend_from_slice(&[header(port::PLATFORM, 1), 0x00]),
            Uplink::GetFirmwareVersion => out.extend_from_slice(&[header(port::PLATFORM, 1), 0x01]),
            Uplink::PlatformArm { arm } => {
                out.extend_from_slice(&[header(port::PLATFORM, 0), PLATFORM_ARM, u8::from(*arm)])
            }
            Uplink::PlatformRecoverCrash => {
                out.extend_from_slice(&[header(port::PLATFORM, 0), PLATFORM_RECOVER_CRASH])
            }
            Uplink::LegacyEmergencyStop => {
                out.extend_from_slice(&[header(port::LOCALIZATION, CH_LOC_GENERIC), LOC_EMERGENCY_STOP])
            }
            Uplink::LegacyEmergencyStopWatchdog => out.extend_from_slice(&[
                header(port::LOCALIZATION, CH_LOC_GENERIC),
                LOC_EMERGENCY_STOP_WATCHDOG,
            ]),
            Uplink::LinkServiceSource => out.extend_from_slice(&[header(port::LINK, 1), 0x00]),
            Uplink::Echo(data) => {
                out.push(header(port::LINK, 0));
                out.extend_from_slice(data);
            }
            Uplink::Null(data) => {
                out.push(0xFF);
                out.extend_from_slice(data);
            }
            Uplink::TocInfo { port } => out.extend_from_slice(&[header(*port, 0), TOC_INFO]),
            Uplink::TocItem { port, id } => {
                out.extend_from_slice(&[header(*port, 0), TOC_GET_ITEM]);
                out.extend_from_slice(&id.to_le_bytes());
            }
            Uplink::MemoryCount => out.extend_from_slice(&[header(port::MEM, 0), 0x01]),
            Uplink::LogControl(control) => encode_log_control(control, out),
            Uplink::ParamRead { id } => {
                out.push(header(port::PARAM, 1));
                out.extend_from_slice(&id.to_le_bytes());
            }
            Uplink::ParamWrite { id, value } => {
                out.push(header(port::PARAM, 2));
                out.extend_from_slice(&id.to_le_bytes());
                out.extend_from_slice(value);
            }
        }
    }

    /// Decodes one whole packet, header first.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let (p, ch) = open(bytes)?;
        if is_null(bytes[0]) {
            return Ok(Uplink::Null(payload(bytes)));
        }
        let at = (p, ch);
        match at {
            (port::COMMANDER_GENERIC, CH_SETPOINT) => decode_setpoint(bytes).map(Uplink::Setpoint),
            (port::COMMANDER_GENERIC, CH_META) => decode_commander_meta(at, bytes),
            (port::LOCALIZATION, CH_EXT_POSITION) => {
                let r = Reader::new(bytes, "external position");
                r.exact(13)?;
                Ok(Uplink::ExternalPosition { position_m: r.f32s(1)? })
            }
            (port::LOCALIZATION, CH_LOC_GENERIC) => decode_localization_generic(at, bytes),
            (port::LOCALIZATION, CH_EXT_POSITION_PACKED) => decode_packed_positions(bytes),
            (port::SETPOINT_HL, _) => decode_high_level(bytes).map(Uplink::HighLevel),
            (port::SUPERVISOR, 1) => decode_supervisor_command(at, bytes),
            (port::SUPERVISOR, 0) => request(
                at,
                bytes,
                (0x0C, "supervisor state query"),
                Uplink::Supervisor(SupervisorCommand::GetStateBitfield),
            ),
            (port::PLATFORM, 0) => decode_platform_command(at, bytes),
            (port::PLATFORM, 1) => match Reader::new(bytes, "packet").u8(1)? {
                0x01 => request(at, bytes, (0x01, "firmware-version request"), Uplink::GetFirmwareVersion),
                _ => request(at, bytes, (0x00, "protocol-version request"), Uplink::GetProtocolVersion),
            },
            (port::LINK, 1) => {
                request(at, bytes, (0x00, "link-service source request"), Uplink::LinkServiceSource)
            }
            (port::LINK, 0) => Ok(Uplink::Echo(payload(bytes))),
            (port::LOG | port::PARAM, 0) => decode_toc_request(at, bytes),
            (port::MEM, 0) => request(at, bytes, (0x01, "memory count request"), Uplink::MemoryCount),
            (port::LOG, 1) => decode_log_control(bytes).map(Uplink::LogControl),
            (port::PARAM, 1) => {
                let r = Reader::new(bytes, "param read");
                r.exact(3)?;
                Ok(Uplink::ParamRead { id: r.u16(1)? })
            }
            (port::PARAM, 2) => decode_param_write(bytes),
            _ => Err(DecodeError::UnknownChannel { port: p, channel: ch }),
        }
    }
}

/// The kind byte at offset 1 of a packet on `(port, channel)` names nothing known.
fn unknown_kind((port, channel): (u8, u8), kind: u8) -> DecodeError {
    DecodeError::UnknownKind { port, channel, kind, offset: 1 }
}

/// Everything after the header, for the packets that carry bytes through unread.
fn payload(bytes: &[u8]) -> heapless::Vec<u8, MAX_PAYLOAD> {
    let mut data = heapless::Vec::new();
    // `open` capped the packet at 31 bytes, so the payload fits.
    let _ = data.extend_from_slice(&bytes[1..]);
    data
}

/// A request that is its kind byte alone: `kind` with `what` naming it in a length error.
/// The kind is read first, so a packet of another kind is reported as that, not as too long.
fn request(
    at: (u8, u8),
    bytes: &[u8],
    (kind, what): (u8, &'static str),
    packet: Uplink,
) -> Result<Uplink, DecodeError> {
    match Reader::new(bytes, "packet").u8(1)? {
        k if k == kind => {
            Reader::new(bytes, what).exact(2)?;
            Ok(packet)
        }
        k => Err(unknown_kind(at, k)),
    }
}

fn encode_setpoint(s: &CrtpSetpoint, out: &mut Vec<u8>) {
    out.push(header(port::COMMANDER_GENERIC, CH_SETPOINT));
    match *s {
        CrtpSetpoint::Stop => out.push(0),
        CrtpSetpoint::Position { position_m, yaw_deg } => {
            out.push(7);
            put_f32s(out, &position_m);
            put_f32s(out, &[yaw_deg]);
        }
        CrtpSetpoint::VelocityWorld { velocity_mps, yaw_rate_deg_s } => {
            out.push(8);
            put_f32s(out, &velocity_mps);
            put_f32s(out, &[yaw_rate_deg_s]);
        }
        CrtpSetpoint::Hover { vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m } => {
            out.push(10);
            put_f32s(out, &[vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m]);
        }
    }
}

fn encode_packed_positions(items: &[PackedPosition], out: &mut Vec<u8>) {
    out.push(header(port::LOCALIZATION, CH_EXT_POSITION_PACKED));
    for item in items {
        out.push(item.id);
        for c in item.position_m {
            out.extend_from_slice(&to_mm(c).to_le_bytes());
        }
    }
}

fn encode_packed_poses(items: &[PackedPose], out: &mut Vec<u8>) {
    out.extend_from_slice(&[header(port::LOCALIZATION, CH_LOC_GENERIC), LOC_EXT_POSE_PACKED]);
    for item in items {
        out.push(item.id);
        for c in item.position_m {
            out.extend_from_slice(&to_mm(c).to_le_bytes());
        }
        out.extend_from_slice(&quat::compress(item.quat_xyzw).to_le_bytes());
    }
}

/// Commands go on channel 1, the state query on channel 0.
fn encode_supervisor(cmd: &SupervisorCommand, out: &mut Vec<u8>) {
    match cmd {
        SupervisorCommand::Arm { arm } => {
            out.extend_from_slice(&[header(port::SUPERVISOR, 1), 0x01, u8::from(*arm)])
        }
        SupervisorCommand::RecoverCrash => out.extend_from_slice(&[header(port::SUPERVISOR, 1), 0x02]),
        SupervisorCommand::EmergencyStop => out.extend_from_slice(&[header(port::SUPERVISOR, 1), 0x03]),
        SupervisorCommand::EmergencyStopWatchdog => {
            out.extend_from_slice(&[header(port::SUPERVISOR, 1), 0x04])
        }
        SupervisorCommand::GetStateBitfield => out.extend_from_slice(&[header(port::SUPERVISOR, 0), 0x0C]),
    }
}

fn encode_log_control(control: &LogControl, out: &mut Vec<u8>) {
    out.push(header(port::LOG, 1));
    match control {
        LogControl::CreateBlock { block, variables } => {
            out.extend_from_slice(&[0x06, *block]);
            put_variables(out, variables);
        }
        LogControl::AppendBlock { block, variables } => {
            out.extend_from_slice(&[0x07, *block]);
            put_variables(out, variables);
        }
        LogControl::DeleteBlock { block } => out.extend_from_slice(&[0x02, *block]),
        LogControl::StartBlock { block, period_10ms } => out.extend_from_slice(&[0x03, *block, *period_10ms]),
        LogControl::StopBlock { block } => out.extend_from_slice(&[0x04, *block]),
        LogControl::Reset => out.push(0x05),
    }
}

/// Port 7 channel 1: only notify-setpoints-stop is defined there.
fn decode_commander_meta(at: (u8, u8), bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let r = Reader::new(bytes, "notify-setpoints-stop");
    match r.u8(1)? {
        0 => {
            r.exact(6)?;
            Ok(Uplink::NotifySetpointsStop { remain_valid_ms: r.u32(2)? })
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// Port 13 channel 0, the platform commands: legacy arming and crash recovery (the
/// continuous-wave radio test is not decoded: nothing here sends it).
fn decode_platform_command(at: (u8, u8), bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let r = Reader::new(bytes, "platform command");
    match r.u8(1)? {
        PLATFORM_ARM => {
            r.exact(3)?;
            Ok(Uplink::PlatformArm { arm: r.u8(2)? != 0 })
        }
        PLATFORM_RECOVER_CRASH => {
            r.exact(2)?;
            Ok(Uplink::PlatformRecoverCrash)
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// Port 6 channel 1, the generic localization channel: poses, and the legacy emergency
/// stops, kept apart from the supervisor port's so that a model of a release can tell
/// which port a stop came by.
fn decode_localization_generic(at: (u8, u8), bytes: &[u8]) -> Result<Uplink, DecodeError> {
    match Reader::new(bytes, "packet").u8(1)? {
        LOC_EXT_POSE => {
            let r = Reader::new(bytes, "external pose");
            r.exact(30)?;
            Ok(Uplink::ExternalPose { position_m: r.f32s(2)?, quat_xyzw: r.f32s(14)? })
        }
        LOC_EXT_POSE_PACKED => decode_packed_poses(bytes),
        LOC_EMERGENCY_STOP => {
            Reader::new(bytes, "legacy emergency stop").exact(2)?;
            Ok(Uplink::LegacyEmergencyStop)
        }
        LOC_EMERGENCY_STOP_WATCHDOG => {
            Reader::new(bytes, "legacy emergency-stop watchdog").exact(2)?;
            Ok(Uplink::LegacyEmergencyStopWatchdog)
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// Port 9 channel 1: arming carries one byte more than the other commands.
fn decode_supervisor_command(at: (u8, u8), bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let r = Reader::new(bytes, "supervisor command");
    let cmd = match r.u8(1)? {
        0x01 => {
            r.exact(3)?;
            SupervisorCommand::Arm { arm: r.u8(2)? != 0 }
        }
        0x02 => SupervisorCommand::RecoverCrash,
        0x03 => SupervisorCommand::EmergencyStop,
        0x04 => SupervisorCommand::EmergencyStopWatchdog,
        k => return Err(unknown_kind(at, k)),
    };
    if !matches!(cmd, SupervisorCommand::Arm { .. }) {
        r.exact(2)?;
    }
    Ok(Uplink::Supervisor(cmd))
}

/// Channel 0 of the log and param ports: the same TOC requests for either table.
fn decode_toc_request(at: (u8, u8), bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let (p, _) = at;
    match Reader::new(bytes, "packet").u8(1)? {
        TOC_INFO => {
            Reader::new(bytes, "TOC info request").exact(2)?;
            Ok(Uplink::TocInfo { port: p })
        }
        TOC_GET_ITEM => {
            let r = Reader::new(bytes, "TOC item request");
            r.exact(4)?;
            Ok(Uplink::TocItem { port: p, id: r.u16(2)? })
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// Port 2 channel 2: a value of one to eight bytes after the id.
fn decode_param_write(bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let r = Reader::new(bytes, "param write");
    r.at_least(4)?;
    let mut value = heapless::Vec::new();
    if value.extend_from_slice(r.rest(3)).is_err() {
        return Err(DecodeError::Length { what: "param write", expected: 11, got: bytes.len() });
    }
    Ok(Uplink::ParamWrite { id: r.u16(1)?, value })
}

fn put_variables(out: &mut Vec<u8>, variables: &[LogVariable]) {
    for v in variables {
        out.push(v.log_type);
        out.extend_from_slice(&v.id.to_le_bytes());
    }
}

fn encode_high_level(hl: &HighLevel, out: &mut Vec<u8>) {
    out.push(header(port::SETPOINT_HL, 0));
    match *hl {
        HighLevel::SetGroupMask { group_mask } => out.extend_from_slice(&[0, group_mask]),
        HighLevel::Stop { group_mask } => out.extend_from_slice(&[3, group_mask]),
        HighLevel::Takeoff { group_mask, height_m, yaw_rad, use_current_yaw, duration_s }
        | HighLevel::Land { group_mask, height_m, yaw_rad, use_current_yaw, duration_s } => {
            let id = if matches!(hl, HighLevel::Takeoff { .. }) { 7 } else { 8 };
            out.extend_from_slice(&[id, group_mask]);
            put_f32s(out, &[height_m, yaw_rad]);
            out.push(u8::from(use_current_yaw));
            put_f32s(out, &[duration_s]);
        }
        HighLevel::GoTo { group_mask, relative, linear, position_m, yaw_rad, duration_s } => {
            out.extend_from_slice(&[12, group_mask, u8::from(relative), u8::from(linear)]);
            put_f32s(out, &position_m);
            put_f32s(out, &[yaw_rad, duration_s]);
        }
    }
}
