//! Decoding the payloads of the uplink packets that carry more than a kind byte: setpoints,
//! high-level commands, packed poses and log control.

use super::super::commands::{CrtpSetpoint, HighLevel, LogControl, LogVariable, PackedPose, PackedPosition};
use super::super::{DecodeError, Reader, port, quat, split_header};
use super::CH_SETPOINT;
use super::Uplink;

pub(super) fn decode_setpoint(bytes: &[u8]) -> Result<CrtpSetpoint, DecodeError> {
    let r = Reader::new(bytes, "setpoint");
    let kind = r.u8(1)?;
    let four = || -> Result<[f32; 4], DecodeError> {
        let r = Reader::new(bytes, "setpoint of four floats");
        r.exact(18)?;
        r.f32s(2)
    };
    Ok(match kind {
        0 => {
            Reader::new(bytes, "stop setpoint").exact(2)?;
            CrtpSetpoint::Stop
        }
        7 => {
            let [x, y, z, yaw_deg] = four()?;
            CrtpSetpoint::Position { position_m: [x, y, z], yaw_deg }
        }
        8 => {
            let [vx, vy, vz, yaw_rate_deg_s] = four()?;
            CrtpSetpoint::VelocityWorld { velocity_mps: [vx, vy, vz], yaw_rate_deg_s }
        }
        10 => {
            let [vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m] = four()?;
            CrtpSetpoint::Hover { vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m }
        }
        k => {
            return Err(DecodeError::UnknownKind {
                port: port::COMMANDER_GENERIC,
                channel: CH_SETPOINT,
                kind: k,
                offset: 1,
            });
        }
    })
}

pub(super) fn decode_high_level(bytes: &[u8]) -> Result<HighLevel, DecodeError> {
    let r = Reader::new(bytes, "high-level command");
    let id = r.u8(1)?;
    Ok(match id {
        0 | 3 => {
            let r = Reader::new(bytes, "high-level group-mask or stop command");
            r.exact(3)?;
            let group_mask = r.u8(2)?;
            if id == 0 { HighLevel::SetGroupMask { group_mask } } else { HighLevel::Stop { group_mask } }
        }
        7 | 8 => {
            let r = Reader::new(bytes, "high-level takeoff or land");
            r.exact(16)?;
            let group_mask = r.u8(2)?;
            let height_m = r.f32(3)?;
            let yaw_rad = r.f32(7)?;
            let use_current_yaw = r.bool(11)?;
            let duration_s = r.f32(12)?;
            if id == 7 {
                HighLevel::Takeoff { group_mask, height_m, yaw_rad, use_current_yaw, duration_s }
            } else {
                HighLevel::Land { group_mask, height_m, yaw_rad, use_current_yaw, duration_s }
            }
        }
        12 => {
            let r = Reader::new(bytes, "high-level go-to");
            r.exact(25)?;
            HighLevel::GoTo {
                group_mask: r.u8(2)?,
                relative: r.bool(3)?,
                linear: r.bool(4)?,
                position_m: r.f32s(5)?,
                yaw_rad: r.f32(17)?,
                duration_s: r.f32(21)?,
            }
        }
        k => {
            let (p, ch) = split_header(bytes[0]);
            return Err(DecodeError::UnknownKind { port: p, channel: ch, kind: k, offset: 1 });
        }
    })
}

/// Metres from the packed broadcasts' millimetres.
pub(super) fn mm_at(r: &Reader<'_>, offset: usize) -> Result<[f32; 3], DecodeError> {
    let mut out = [0.0; 3];
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = f32::from(r.i16(offset + 2 * i)?) / 1000.0;
    }
    Ok(out)
}

pub(super) fn decode_packed_positions(bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let what = "packed external positions";
    let r = Reader::new(bytes, what);
    let body = bytes.len() - 1;
    if body == 0 || !body.is_multiple_of(7) || body / 7 > 4 {
        let expected = (body / 7).clamp(1, 4) * 7 + 1;
        return Err(DecodeError::Length { what, expected, got: bytes.len() });
    }
    let mut items = heapless::Vec::new();
    for i in 0..body / 7 {
        let at = 1 + 7 * i;
        let item = PackedPosition { id: r.u8(at)?, position_m: mm_at(&r, at + 1)? };
        // At most four items: checked above.
        let _ = items.push(item);
    }
    Ok(Uplink::PackedPositions(items))
}

pub(super) fn decode_packed_poses(bytes: &[u8]) -> Result<Uplink, DecodeError> {
    let what = "packed external poses";
    let r = Reader::new(bytes, what);
    let body = bytes.len() - 2;
    if body == 0 || !body.is_multiple_of(11) || body / 11 > 2 {
        let expected = (body / 11).clamp(1, 2) * 11 + 2;
        return Err(DecodeError::Length { what, expected, got: bytes.len() });
    }
    let mut items = heapless::Vec::new();
    for i in 0..body / 11 {
        let at = 2 + 11 * i;
        let item = PackedPose {
            id: r.u8(at)?,
            position_m: mm_at(&r, at + 1)?,
            quat_xyzw: quat::decompress(r.u32(at + 7)?),
        };
        // At most two items: checked above.
        let _ = items.push(item);
    }
    Ok(Uplink::PackedPoses(items))
}

pub(super) fn decode_log_control(bytes: &[u8]) -> Result<LogControl, DecodeError> {
    let r = Reader::new(bytes, "log control");
    let cmd = r.u8(1)?;
    let block = |what| {
        let r = Reader::new(bytes, what);
        r.exact(3)?;
        r.u8(2)
    };
    Ok(match cmd {
        0x02 => LogControl::DeleteBlock { block: block("log delete-block")? },
        0x04 => LogControl::StopBlock { block: block("log stop-block")? },
        0x03 => {
            let r = Reader::new(bytes, "log start-block");
            r.exact(4)?;
            LogControl::StartBlock { block: r.u8(2)?, period_10ms: r.u8(3)? }
        }
        0x05 => {
            Reader::new(bytes, "log reset").exact(2)?;
            LogControl::Reset
        }
        0x06 | 0x07 => {
            let what = if cmd == 0x06 { "log create-block" } else { "log append-block" };
            let r = Reader::new(bytes, what);
            r.at_least(3)?;
            let body = bytes.len() - 3;
            if !body.is_multiple_of(3) {
                return Err(DecodeError::Length { what, expected: 3 + body / 3 * 3, got: bytes.len() });
            }
            let mut variables = heapless::Vec::new();
            for i in 0..body / 3 {
                let at = 3 + 3 * i;
                // At most nine variables fit in 31 bytes.
                let _ = variables.push(LogVariable { log_type: r.u8(at)?, id: r.u16(at + 1)? });
            }
            let block = r.u8(2)?;
            if cmd == 0x06 {
                LogControl::CreateBlock { block, variables }
            } else {
                LogControl::AppendBlock { block, variables }
            }
        }
        k => return Err(DecodeError::UnknownKind { port: port::LOG, channel: 1, kind: k, offset: 1 }),
    })
}
