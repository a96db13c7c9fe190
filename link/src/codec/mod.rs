//! The CRTP codec: typed packets to and from the bytes the Crazyflie firmware and cflib use.
//!
//! Pure: no I/O, no clock. [`Uplink`] is what a ground station sends, [`Downlink`] what a
//! Crazyflie answers; the two are separate types because the same port and channel carry
//! different layouts in each direction (a TOC-info request is one byte, its answer seven).
//! `encode` appends header and payload to a caller's buffer; `decode` takes one whole
//! packet (header first) and returns a value or a [`DecodeError`] naming what was wrong
//! and where. Decoding never panics, whatever the bytes (property test and fuzz target).
//!
//! Header convention: encoders set header bits 3..2 to `11`, as cflib does, so UDP peers
//! written for cflib accept our packets; decoders mask the header with `0xF3`, so packets
//! from crazyflie-lib (bits `00`) and radio packets carrying safelink counters decode the
//! same. Layouts and vectors: `docs/link.md` and the tests below.

mod commands;
mod downlink;
pub mod quat;
mod uplink;

pub use commands::{
    CrtpSetpoint, HighLevel, LogControl, LogVariable, PackedPose, PackedPosition, SupervisorCommand,
};
pub use downlink::{Downlink, TocItemName};
pub use uplink::Uplink;

/// The largest CRTP packet: one header byte and 30 payload bytes (`CRTP_MAX_DATA_SIZE`).
pub const MAX_PACKET: usize = 31;
/// The largest CRTP payload.
pub const MAX_PAYLOAD: usize = 30;
/// Header bits 3..2 that every encoder sets (cflib's legacy-bootloader convention).
const LEGACY_BITS: u8 = 0x0C;

/// CRTP port numbers the codec knows (firmware `crtp.h`).
pub mod port {
    /// Console text from the drone.
    pub const CONSOLE: u8 = 0;
    /// Parameters: TOC, read, write.
    pub const PARAM: u8 = 2;
    /// Legacy roll/pitch/yaw/thrust commander.
    pub const COMMANDER: u8 = 3;
    /// Memory subsystem.
    pub const MEM: u8 = 4;
    /// Log subsystem: TOC, block control, block data.
    pub const LOG: u8 = 5;
    /// External position and pose, packed broadcasts.
    pub const LOCALIZATION: u8 = 6;
    /// Generic commander: setpoints (channel 0) and meta commands (channel 1).
    pub const COMMANDER_GENERIC: u8 = 7;
    /// High-level commander.
    pub const SETPOINT_HL: u8 = 8;
    /// Supervisor: arming, emergency stop, state.
    pub const SUPERVISOR: u8 = 9;
    /// Platform: protocol version.
    pub const PLATFORM: u8 = 13;
    /// Link control: the link service and the null packet.
    pub const LINK: u8 = 15;
}

/// Bits of the supervisor state bitfield ([`Downlink::StateBitfield`], firmware `supervisor.c`).
pub mod supervisor_bits {
    /// The drone may be armed.
    pub const CAN_BE_ARMED: u16 = 1 << 0;
    /// Motors armed.
    pub const IS_ARMED: u16 = 1 << 1;
    /// Armed automatically (no arming required by the build).
    pub const IS_AUTO_ARMED: u16 = 1 << 2;
    /// Ready to fly.
    pub const CAN_FLY: u16 = 1 << 3;
    /// Flying.
    pub const IS_FLYING: u16 = 1 << 4;
    /// Tumbled.
    pub const IS_TUMBLED: u16 = 1 << 5;
    /// Locked: only a reboot recovers.
    pub const IS_LOCKED: u16 = 1 << 6;
    /// Crashed: a recovery request is needed.
    pub const IS_CRASHED: u16 = 1 << 7;
    /// The high-level commander is in control.
    pub const HL_CONTROL_ACTIVE: u16 = 1 << 8;
    /// The high-level trajectory finished.
    pub const HL_TRAJ_FINISHED: u16 = 1 << 9;
    /// The high-level commander is disabled (streamed setpoints took over).
    pub const HL_CONTROL_DISABLED: u16 = 1 << 10;
}

/// The header byte for `port` and `channel` in the encoders' convention.
pub const fn header(port: u8, channel: u8) -> u8 {
    ((port & 0x0F) << 4) | LEGACY_BITS | (channel & 0x03)
}

/// Port and channel of a header byte, ignoring the safelink/legacy bits 3..2.
pub const fn split_header(header: u8) -> (u8, u8) {
    (header >> 4, header & 0x03)
}

/// Whether a header marks a null packet (port 15, channel 3), whatever bits 3..2 hold.
pub const fn is_null(header: u8) -> bool {
    header & 0xF3 == 0xF3
}

/// Why bytes are not a packet the codec knows. Offsets count from the header byte (0).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// A CRTP packet needs at least its header byte.
    #[error("empty packet: a CRTP packet has at least a header byte")]
    Empty,
    /// More than 31 bytes cannot come from a Crazyflie or a Crazyradio.
    #[error("packet of {len} bytes is longer than the 31-byte CRTP maximum")]
    TooLong {
        /// Length of the packet, header included.
        len: usize,
    },
    /// The port and channel carry nothing this codec decodes in this direction.
    #[error("no known packet on port {port} channel {channel}")]
    UnknownChannel {
        /// CRTP port (0..15).
        port: u8,
        /// CRTP channel (0..3).
        channel: u8,
    },
    /// The type or command byte is not one the codec knows on this port and channel.
    #[error("unknown type or command {kind:#04x} at offset {offset} on port {port} channel {channel}")]
    UnknownKind {
        /// CRTP port.
        port: u8,
        /// CRTP channel.
        channel: u8,
        /// The unknown byte.
        kind: u8,
        /// Where it sits.
        offset: usize,
    },
    /// The packet is shorter or longer than its kind's layout.
    #[error("{what} needs {expected} bytes (header included), got {got}")]
    Length {
        /// The kind of packet being decoded.
        what: &'static str,
        /// The length its layout needs (or the minimum, for variable-length kinds).
        expected: usize,
        /// The length received.
        got: usize,
    },
    /// A field holds a value its layout does not allow.
    #[error("{what}: invalid value {value} at offset {offset}")]
    Field {
        /// The field.
        what: &'static str,
        /// Where it sits.
        offset: usize,
        /// The value found.
        value: u32,
    },
}

/// Reads little-endian fields of one packet, header at offset 0.
struct Reader<'a> {
    bytes: &'a [u8],
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], what: &'static str) -> Self {
        Self { bytes, what }
    }

    /// Fails unless the packet is exactly `len` bytes long.
    fn exact(&self, len: usize) -> Result<(), DecodeError> {
        if self.bytes.len() == len { Ok(()) } else { Err(self.length(len)) }
    }

    /// Fails unless the packet is at least `len` bytes long.
    fn at_least(&self, len: usize) -> Result<(), DecodeError> {
        if self.bytes.len() >= len { Ok(()) } else { Err(self.length(len)) }
    }

    fn length(&self, expected: usize) -> DecodeError {
        DecodeError::Length { what: self.what, expected, got: self.bytes.len() }
    }

    fn array<const N: usize>(&self, offset: usize) -> Result<[u8; N], DecodeError> {
        self.bytes
            .get(offset..offset + N)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| self.length(offset + N))
    }

    fn u8(&self, offset: usize) -> Result<u8, DecodeError> {
        self.bytes.get(offset).copied().ok_or_else(|| self.length(offset + 1))
    }

    fn bool(&self, offset: usize) -> Result<bool, DecodeError> {
        match self.u8(offset)? {
            0 => Ok(false),
            1 => Ok(true),
            value => Err(DecodeError::Field { what: self.what, offset, value: value.into() }),
        }
    }

    fn u16(&self, offset: usize) -> Result<u16, DecodeError> {
        self.array(offset).map(u16::from_le_bytes)
    }

    fn i16(&self, offset: usize) -> Result<i16, DecodeError> {
        self.array(offset).map(i16::from_le_bytes)
    }

    fn u32(&self, offset: usize) -> Result<u32, DecodeError> {
        self.array(offset).map(u32::from_le_bytes)
    }

    fn f32(&self, offset: usize) -> Result<f32, DecodeError> {
        self.array(offset).map(f32::from_le_bytes)
    }

    fn f32s<const N: usize>(&self, offset: usize) -> Result<[f32; N], DecodeError> {
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = self.f32(offset + 4 * i)?;
        }
        Ok(out)
    }

    fn rest(&self, offset: usize) -> &'a [u8] {
        self.bytes.get(offset..).unwrap_or(&[])
    }
}

/// Checks the length limits shared by both directions and splits the header.
fn open(bytes: &[u8]) -> Result<(u8, u8), DecodeError> {
    match bytes.first() {
        None => Err(DecodeError::Empty),
        Some(_) if bytes.len() > MAX_PACKET => Err(DecodeError::TooLong { len: bytes.len() }),
        Some(&h) => Ok(split_header(h)),
    }
}

fn put_f32s(out: &mut Vec<u8>, values: &[f32]) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Metres to the packed broadcasts' millimetres, saturating at the i16 range (±32.767 m).
fn to_mm(metres: f32) -> i16 {
    (metres * 1000.0).round().clamp(i16::MIN.into(), i16::MAX.into()) as i16
}

#[cfg(test)]
mod tests;
