//! Packets a Crazyflie sends to the ground station: the answers the handshake and the
//! subsystems wait for, and streamed log data.

use super::{DecodeError, MAX_PAYLOAD, Reader, header, is_null, open, port};

/// One packet from a Crazyflie to the ground station.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Downlink {
    /// An empty acknowledgement or null packet (`(header & 0xF3) == 0xF3`); it answers the
    /// `0xFF` probe of cflib's UDP driver.
    Null,
    /// Port 13 channel 1 `[0x00, version]`: the firmware writes the version as a 32-bit
    /// int (`versionCommandProcess`), so the payload is 5 bytes; a 2-byte answer (older
    /// simulators) is read too.
    ProtocolVersion(u8),
    /// Port 13 channel 1 `[0x01, tag…]`: the firmware's release tag (`V_STAG`, not
    /// NUL-terminated), e.g. `2025.09`, or `2025.09 +12` for a build past a release.
    FirmwareVersion(heapless::String<MAX_PAYLOAD>),
    /// Port 13 channel 0: the firmware echoes every platform command it handled
    /// (`platformserviceHandler`), its first data byte overwritten with the result: a legacy
    /// arming request `[0x01, arm]` comes back as `[0x01, success]`.
    PlatformEcho(heapless::Vec<u8, MAX_PAYLOAD>),
    /// Port 15 channel 1: the link-service source string ("Bitcraze Crazyflie").
    LinkServiceSource(heapless::String<MAX_PAYLOAD>),
    /// Port 15 channel 0: an echoed payload.
    Echo(heapless::Vec<u8, MAX_PAYLOAD>),
    /// Size and CRC of the log or param TOC (`[0x03, n u16, crc u32, …]`); the log
    /// answer adds the block limits, which crazyflie-lib ignores.
    TocInfo {
        /// [`port::LOG`] or [`port::PARAM`].
        port: u8,
        /// Number of entries.
        count: u16,
        /// CRC identifying this TOC, the key of TOC caches.
        crc: u32,
        /// Log only: the most blocks and the most variables the drone holds.
        log_limits: Option<(u8, u8)>,
    },
    /// One TOC entry (`[0x02, id u16, type, group\0, name\0]`).
    TocItem {
        /// [`port::LOG`] or [`port::PARAM`].
        port: u8,
        /// Entry index.
        id: u16,
        /// Type byte: log types 1..8, param types in the low nibble with flags above.
        item_type: u8,
        /// Group and name.
        name: TocItemName,
    },
    /// Port 4 channel 0 `[0x01, count]`.
    MemoryCount(u8),
    /// Port 5 channel 1 `[command, block, error]`: the answer to every log control command
    /// (0 = success, else an errno such as ENOENT 2, ENOMEM 12, EEXIST 17).
    LogControlAck {
        /// The command answered.
        command: u8,
        /// The block (anything for a reset).
        block: u8,
        /// 0 on success.
        error: u8,
    },
    /// Port 5 channel 2 `[block, timestamp u24, values…]`: one sample of a log block.
    LogData {
        /// Block id.
        block: u8,
        /// Drone time, ms (24 bits on the wire).
        timestamp_ms: u32,
        /// The block's variables, packed little-endian in block order.
        values: heapless::Vec<u8, 26>,
    },
    /// Port 2 channel 1 `[id u16, status, value…]`: a param read answer.
    ParamValue {
        /// Param TOC index.
        id: u16,
        /// 0 on success.
        status: u8,
        /// Value bytes.
        value: heapless::Vec<u8, 8>,
    },
    /// Port 2 channel 2 `[id u16, value…]`: a param write answer echoing the value stored.
    ParamWritten {
        /// Param TOC index.
        id: u16,
        /// Value bytes as stored.
        value: heapless::Vec<u8, 8>,
    },
    /// Port 8 `[command, group mask, 0, ret]`: the high-level commander's reply.
    HighLevelAck {
        /// Command id answered.
        command: u8,
        /// Return code, 0 = accepted.
        ret: u8,
    },
    /// Port 9 channel 1 `[0x81, success, armed]`.
    ArmAck {
        /// The request was carried out.
        success: bool,
        /// The drone is armed now.
        armed: bool,
    },
    /// Port 9 channel 1 `[0x82, success, !crashed]`.
    RecoverAck {
        /// The request was carried out.
        success: bool,
        /// The drone is no longer crashed.
        recovered: bool,
    },
    /// Port 9 channel 0 `[0x8C, bits u16]`; bit meanings in [`super::supervisor_bits`].
    StateBitfield(u16),
}

/// The group and name of a TOC entry; together at most 26 bytes with their two NULs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TocItemName {
    /// Group, e.g. `pm`.
    pub group: heapless::String<26>,
    /// Name, e.g. `vbat`.
    pub name: heapless::String<26>,
}

impl TocItemName {
    /// Splits `group.name`; `None` if there is no dot, a NUL, or it does not fit a packet.
    pub fn parse(full: &str) -> Option<Self> {
        let (group, name) = full.split_once('.')?;
        if full.contains('\0') || group.len() + name.len() + 2 > 26 {
            return None;
        }
        Some(Self { group: group.try_into().ok()?, name: name.try_into().ok()? })
    }
}

impl Downlink {
    /// Appends header and payload to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Downlink::Null => out.push(0xFF),
            Downlink::ProtocolVersion(v) => {
                out.extend_from_slice(&[header(port::PLATFORM, 1), 0x00]);
                out.extend_from_slice(&u32::from(*v).to_le_bytes());
            }
            Downlink::FirmwareVersion(tag) => {
                out.extend_from_slice(&[header(port::PLATFORM, 1), 0x01]);
                out.extend_from_slice(&tag.as_bytes()[..tag.len().min(MAX_PAYLOAD - 1)]);
            }
            Downlink::PlatformEcho(data) => {
                out.push(header(port::PLATFORM, 0));
                out.extend_from_slice(data);
            }
            Downlink::LinkServiceSource(s) => {
                out.push(header(port::LINK, 1));
                out.extend_from_slice(s.as_bytes());
            }
            Downlink::Echo(data) => {
                out.push(header(port::LINK, 0));
                out.extend_from_slice(data);
            }
            Downlink::TocInfo { port, count, crc, log_limits } => {
                out.extend_from_slice(&[header(*port, 0), 0x03]);
                out.extend_from_slice(&count.to_le_bytes());
                out.extend_from_slice(&crc.to_le_bytes());
                if let Some((blocks, variables)) = log_limits {
                    out.extend_from_slice(&[*blocks, *variables]);
                }
            }
            Downlink::TocItem { port, id, item_type, name } => {
                out.extend_from_slice(&[header(*port, 0), 0x02]);
                out.extend_from_slice(&id.to_le_bytes());
                out.push(*item_type);
                out.extend_from_slice(name.group.as_bytes());
                out.push(0);
                out.extend_from_slice(name.name.as_bytes());
                out.push(0);
            }
            Downlink::MemoryCount(n) => out.extend_from_slice(&[header(port::MEM, 0), 0x01, *n]),
            Downlink::LogControlAck { command, block, error } => {
                out.extend_from_slice(&[header(port::LOG, 1), *command, *block, *error])
            }
            Downlink::LogData { block, timestamp_ms, values } => {
                out.extend_from_slice(&[header(port::LOG, 2), *block]);
                out.extend_from_slice(&timestamp_ms.to_le_bytes()[..3]);
                out.extend_from_slice(values);
            }
            Downlink::ParamValue { id, status, value } => {
                out.push(header(port::PARAM, 1));
                out.extend_from_slice(&id.to_le_bytes());
                out.push(*status);
                out.extend_from_slice(value);
            }
            Downlink::ParamWritten { id, value } => {
                out.push(header(port::PARAM, 2));
                out.extend_from_slice(&id.to_le_bytes());
                out.extend_from_slice(value);
            }
            Downlink::HighLevelAck { command, ret } => {
                out.extend_from_slice(&[header(port::SETPOINT_HL, 0), *command, 0, 0, *ret])
            }
            Downlink::ArmAck { success, armed } => out.extend_from_slice(&[
                header(port::SUPERVISOR, 1),
                0x81,
                u8::from(*success),
                u8::from(*armed),
            ]),
            Downlink::RecoverAck { success, recovered } => out.extend_from_slice(&[
                header(port::SUPERVISOR, 1),
                0x82,
                u8::from(*success),
                u8::from(*recovered),
            ]),
            Downlink::StateBitfield(bits) => {
                out.extend_from_slice(&[header(port::SUPERVISOR, 0), 0x8C]);
                out.extend_from_slice(&bits.to_le_bytes());
            }
        }
    }

    /// Decodes one whole packet, header first.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let (p, ch) = open(bytes)?;
        if is_null(bytes[0]) {
            return Ok(Downlink::Null);
        }
        let at = (p, ch);
        match at {
            (port::PLATFORM, 0) => Ok(Downlink::PlatformEcho(rest(bytes))),
            (port::PLATFORM, 1) => decode_protocol_version(at, bytes),
            (port::LINK, 0) => Ok(Downlink::Echo(rest(bytes))),
            (port::LINK, 1) => decode_link_service_source(bytes),
            (port::LOG | port::PARAM, 0) => decode_toc(at, bytes),
            (port::MEM, 0) => decode_memory_count(at, bytes),
            (port::LOG, 1) => {
                let r = Reader::new(bytes, "log control answer");
                r.exact(4)?;
                Ok(Downlink::LogControlAck { command: r.u8(1)?, block: r.u8(2)?, error: r.u8(3)? })
            }
            (port::LOG, 2) => decode_log_data(bytes),
            (port::PARAM, 1) => {
                let r = Reader::new(bytes, "param value");
                r.at_least(5)?;
                Ok(Downlink::ParamValue { id: r.u16(1)?, status: r.u8(3)?, value: param_value(&r, 4)? })
            }
            (port::PARAM, 2) => {
                let r = Reader::new(bytes, "param write answer");
                r.at_least(4)?;
                Ok(Downlink::ParamWritten { id: r.u16(1)?, value: param_value(&r, 3)? })
            }
            (port::SETPOINT_HL, _) => {
                let r = Reader::new(bytes, "high-level commander reply");
                r.at_least(5)?;
                Ok(Downlink::HighLevelAck { command: r.u8(1)?, ret: r.u8(4)? })
            }
            (port::SUPERVISOR, 1) => decode_supervisor_answer(at, bytes),
            (port::SUPERVISOR, 0) => decode_supervisor_state(at, bytes),
            _ => Err(DecodeError::UnknownChannel { port: p, channel: ch }),
        }
    }
}

/// The kind byte at offset 1 of a packet on `(port, channel)` names nothing known.
fn unknown_kind((port, channel): (u8, u8), kind: u8) -> DecodeError {
    DecodeError::UnknownKind { port, channel, kind, offset: 1 }
}

/// Everything after the header.
fn rest(bytes: &[u8]) -> heapless::Vec<u8, MAX_PAYLOAD> {
    let mut data = heapless::Vec::new();
    // `open` capped the packet at 31 bytes, so the payload fits.
    let _ = data.extend_from_slice(Reader::new(bytes, "packet").rest(1));
    data
}

/// The version channel's answers: the protocol version (an int32 on the firmware, whose
/// low byte is the version; 2 bytes from a simulator that sends one) and the release tag.
fn decode_protocol_version(at: (u8, u8), bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "protocol version");
    match r.u8(1)? {
        0x00 => {
            if bytes.len() != 3 {
                r.exact(6)?;
            }
            Ok(Downlink::ProtocolVersion(r.u8(2)?))
        }
        0x01 => {
            let tag = Reader::new(bytes, "packet").rest(2);
            let tag = std::str::from_utf8(tag).map_err(|e| DecodeError::Field {
                what: "firmware version (UTF-8)",
                offset: 2 + e.valid_up_to(),
                value: bytes[2 + e.valid_up_to()].into(),
            })?;
            // `open` capped the payload at 30 bytes.
            Ok(Downlink::FirmwareVersion(tag.trim_end_matches('\0').try_into().unwrap_or_default()))
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// The source string must be UTF-8; the error points at its first bad byte.
fn decode_link_service_source(bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "packet");
    let text = std::str::from_utf8(r.rest(1)).map_err(|e| DecodeError::Field {
        what: "link-service source (UTF-8)",
        offset: 1 + e.valid_up_to(),
        value: bytes[1 + e.valid_up_to()].into(),
    })?;
    // `open` capped the payload at 30 bytes.
    Ok(Downlink::LinkServiceSource(text.try_into().unwrap_or_default()))
}

/// Channel 0 of the log and param ports: only the log's TOC info carries the block limits.
fn decode_toc(at: (u8, u8), bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let (p, _) = at;
    match Reader::new(bytes, "packet").u8(1)? {
        0x03 => {
            let r = Reader::new(bytes, "TOC info");
            let log_limits = if p == port::LOG {
                r.exact(10)?;
                Some((r.u8(8)?, r.u8(9)?))
            } else {
                r.exact(8)?;
                None
            };
            Ok(Downlink::TocInfo { port: p, count: r.u16(2)?, crc: r.u32(4)?, log_limits })
        }
        0x02 => decode_toc_item(p, bytes),
        k => Err(unknown_kind(at, k)),
    }
}

fn decode_memory_count(at: (u8, u8), bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "memory count");
    match r.u8(1)? {
        0x01 => {
            r.exact(3)?;
            Ok(Downlink::MemoryCount(r.u8(2)?))
        }
        k => Err(unknown_kind(at, k)),
    }
}

/// The timestamp is 24 bits on the wire, widened here to a `u32`.
fn decode_log_data(bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "log data");
    r.at_least(5)?;
    let stamp = [r.u8(2)?, r.u8(3)?, r.u8(4)?, 0];
    let mut values = heapless::Vec::new();
    // At most 31 - 5 = 26 bytes remain: `open` capped the packet.
    let _ = values.extend_from_slice(r.rest(5));
    Ok(Downlink::LogData { block: r.u8(1)?, timestamp_ms: u32::from_le_bytes(stamp), values })
}

/// Port 9 channel 1: the arm and recover answers share one layout `[kind, success, flag]`;
/// a kind that is neither is reported as unknown whatever its length.
fn decode_supervisor_answer(at: (u8, u8), bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "supervisor answer");
    let kind = r.u8(1)?;
    if !matches!(kind, 0x81 | 0x82) {
        return Err(unknown_kind(at, kind));
    }
    r.exact(4)?;
    let (success, flag) = (r.u8(2)? != 0, r.u8(3)? != 0);
    Ok(if kind == 0x81 {
        Downlink::ArmAck { success, armed: flag }
    } else {
        Downlink::RecoverAck { success, recovered: flag }
    })
}

fn decode_supervisor_state(at: (u8, u8), bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let r = Reader::new(bytes, "supervisor state");
    match r.u8(1)? {
        0x8C => {
            r.exact(4)?;
            Ok(Downlink::StateBitfield(r.u16(2)?))
        }
        k => Err(unknown_kind(at, k)),
    }
}

fn param_value(r: &Reader<'_>, offset: usize) -> Result<heapless::Vec<u8, 8>, DecodeError> {
    let mut value = heapless::Vec::new();
    value.extend_from_slice(r.rest(offset)).map_err(|_| DecodeError::Length {
        what: r.what,
        expected: offset + 8,
        got: r.bytes.len(),
    })?;
    Ok(value)
}

fn decode_toc_item(port: u8, bytes: &[u8]) -> Result<Downlink, DecodeError> {
    let what = "TOC item";
    let r = Reader::new(bytes, what);
    r.at_least(8)?;
    let strings = r.rest(5);
    let field = |offset: usize, value: u32| DecodeError::Field { what, offset, value };
    let mut parts = strings.splitn(3, |b| *b == 0);
    let (Some(group), Some(name), Some(tail)) = (parts.next(), parts.next(), parts.next()) else {
        return Err(field(bytes.len() - 1, bytes[bytes.len() - 1].into()));
    };
    if !tail.is_empty() {
        return Err(field(bytes.len() - tail.len(), tail[0].into()));
    }
    let text = |part: &[u8], offset: usize| -> Result<heapless::String<26>, DecodeError> {
        let s = std::str::from_utf8(part).map_err(|e| field(offset + e.valid_up_to(), 0))?;
        // group and name share at most 26 bytes: `open` capped the packet.
        s.try_into().map_err(|_| field(offset, 0))
    };
    let name = TocItemName { group: text(group, 5)?, name: text(name, 6 + group.len())? };
    Ok(Downlink::TocItem { port, id: r.u16(2)?, item_type: r.u8(4)?, name })
}
