//! Which packets the firmware answers, by what its answer starts with, and which of them a
//! UDP link may send again when no answer came.
//!
//! Byte-level on purpose: the link must recognise every request crazyflie-lib (or rpf's own
//! raw path) sends, including ones [`crate::codec`] has no variant for (memory reads, TOC v1,
//! param misc requests), and a firmware answer is matched the way crazyflie-lib matches it:
//! port, channel and a prefix of the data (`wait_packet` in crazyflie-lib's `crtp_utils.rs`).
//! Layouts: crtp.md §3 (high-level commander), §6 (platform, link service), §9 (handshake);
//! the firmware's `log.c`, `param_logic.c`, `mem.c`, `crtp_commander_high_level.c`.

use crate::codec::{is_null, port, split_header};

/// Log control commands (firmware `log.c`): the answer is `[command, block, errno]`.
const LOG_CREATE: u8 = 0;
const LOG_APPEND: u8 = 1;
const LOG_DELETE: u8 = 2;
const LOG_RESET: u8 = 5;
const LOG_CREATE_V2: u8 = 6;
const LOG_APPEND_V2: u8 = 7;
/// Errnos a repeated log command answers when its first copy was applied.
const EEXIST: u8 = 17;
const ENOENT: u8 = 2;

/// The start of the answer a request waits for: port, channel and the first data bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnswerKey {
    port: u8,
    channel: u8,
    prefix: heapless::Vec<u8, 5>,
}

impl AnswerKey {
    /// Whether `packet` (header first) is an answer with this key.
    pub fn matches(&self, packet: &[u8]) -> bool {
        match packet.split_first() {
            Some((&header, data)) => {
                !is_null(header)
                    && split_header(header) == (self.port, self.channel)
                    && data.starts_with(&self.prefix)
            }
            None => false,
        }
    }

    /// Port and channel, for logs.
    pub fn port_channel(&self) -> (u8, u8) {
        (self.port, self.channel)
    }

    /// The data bytes the answer starts with, for logs.
    pub fn prefix(&self) -> &[u8] {
        &self.prefix
    }
}

/// What kind of request, where the link treats kinds differently.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Nothing special.
    Plain,
    /// A high-level motion command (take-off, land, go-to, stop, trajectory, spiral): a
    /// later flight command replaces it, so it is not sent again after one.
    Motion,
    /// Log block creation: a copy sent again after the first was applied answers EEXIST.
    LogCreate,
    /// Log block deletion: a copy sent again after the first was applied answers ENOENT.
    LogDelete,
}

/// An outgoing packet that the firmware answers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UdpRequest {
    /// What its answer starts with.
    pub key: AnswerKey,
    /// Whether sending it twice does what sending it once does, so it may be sent again.
    pub repeatable: bool,
    /// How the link treats it beyond that.
    pub kind: Kind,
}

/// The request `packet` (header first) is, if the firmware answers it.
///
/// Not requests (no answer, never sent again): setpoints and notify-setpoint-stop (port 7),
/// external positions and poses (port 6), supervisor and platform commands (ports 9 and
/// 13/0: their effect is confirmed by telemetry, docs/failsafes.md), console, link service
/// (crazyflie-lib's ping bounds its own wait) and nulls.
pub fn classify(packet: &[u8]) -> Option<UdpRequest> {
    let (&header, data) = packet.split_first()?;
    if is_null(header) {
        return None;
    }
    let (p, ch) = split_header(header);
    let first = *data.first()?;
    let request = |len: usize, repeatable: bool, kind: Kind| {
        let prefix = heapless::Vec::from_slice(data.get(..len)?).ok()?;
        Some(UdpRequest { key: AnswerKey { port: p, channel: ch, prefix }, repeatable, kind })
    };
    match (p, ch) {
        // GET_PROTOCOL, GET_FIRMWARE, GET_DEVICE_TYPE: `[command, …]`.
        (port::PLATFORM, 1) if first <= 2 => request(1, true, Kind::Plain),
        // TOC: v1 item `[0, id]`, v1 info `[1]`, v2 item `[2, id u16]`, v2 info `[3]`.
        (port::PARAM | port::LOG, 0) => match first {
            0 => request(2, true, Kind::Plain),
            1 | 3 => request(1, true, Kind::Plain),
            2 => request(3, true, Kind::Plain),
            _ => None,
        },
        // Param read `[id u16]` → `[id u16, status, value]`; write `[id u16, value]` → `[id u16, value]`.
        (port::PARAM, 1 | 2) => request(2, true, Kind::Plain),
        // Param misc reads: extended type, persistent state, default value → `[command, id u16, …]`.
        (port::PARAM, 3) if matches!(first, 2 | 4 | 6) => request(3, true, Kind::Plain),
        (port::LOG, 1) => match first {
            LOG_RESET => request(1, true, Kind::Plain),
            LOG_CREATE | LOG_CREATE_V2 => request(2, true, Kind::LogCreate),
            LOG_DELETE => request(2, true, Kind::LogDelete),
            // An append sent twice appends the variables twice if the first copy arrived
            // and only its answer was lost; sent again anyway, since over UDP the request
            // is what gets lost (a full receive queue), docs/link.md.
            LOG_APPEND | LOG_APPEND_V2 | 3 | 4 => request(2, true, Kind::Plain),
            _ => None,
        },
        // Memory count `[1]` → `[1, n]`; details `[2, id]` → `[2, id, …]`.
        (port::MEM, 0) => match first {
            1 => request(1, true, Kind::Plain),
            2 => request(2, true, Kind::Plain),
            _ => None,
        },
        // Memory read `[id, address u32, len]` and write `[id, address u32, data]`: the answer
        // repeats id and address.
        (port::MEM, 1 | 2) => request(5, true, Kind::Plain),
        // High-level commander: answered on the same channel with `[command, …, ret]`.
        (port::SETPOINT_HL, _) => {
            let (repeatable, kind) = high_level(data);
            request(1, repeatable, kind)
        }
        _ => None,
    }
}

/// Whether a high-level command may be sent twice, and its kind. Relative commands move the
/// drone again when applied twice, so they are not repeatable; neither is a command id rpf
/// does not know.
fn high_level(data: &[u8]) -> (bool, Kind) {
    let flag = |at: usize| data.get(at).map(|&b| b != 0);
    let absolute = |at: usize| flag(at) == Some(false);
    match data.first() {
        // SET_GROUP_MASK, DEFINE_TRAJECTORY: configuration, not motion.
        Some(0 | 6) => (true, Kind::Plain),
        // TAKEOFF, LAND (v1), STOP, TAKEOFF_2, LAND_2: absolute.
        Some(1 | 2 | 3 | 7 | 8) => (true, Kind::Motion),
        // GO_TO (v1), START_TRAJECTORY (v1), GO_TO_2: `relative` at offset 2.
        Some(4 | 5 | 12) => (absolute(2), Kind::Motion),
        // START_TRAJECTORY_2: relative position at 2, relative yaw at 3.
        Some(13) => (absolute(2) && absolute(3), Kind::Motion),
        // TAKEOFF / LAND_WITH_VELOCITY: `heightIsRelative` at 6.
        Some(9 | 10) => (absolute(6), Kind::Motion),
        // SPIRAL: always relative to where the drone is.
        Some(11) => (false, Kind::Motion),
        _ => (false, Kind::Motion),
    }
}

/// Whether sending `packet` replaces any high-level motion command still waiting for its
/// answer: a later setpoint (ports 3, 7), high-level command, supervisor or platform command
/// (arming, emergency stop) or legacy emergency stop says what the drone should do now, so an
/// older take-off or land must not be sent again after it (a take-off repeated after a land
/// would lift a landing drone).
pub fn replaces_motion(packet: &[u8]) -> bool {
    let Some((&header, data)) = packet.split_first() else { return false };
    if is_null(header) {
        return false;
    }
    match split_header(header) {
        (port::COMMANDER | port::COMMANDER_GENERIC | port::SETPOINT_HL, _) => true,
        // Supervisor commands, except the emergency-stop watchdog's keepalive `[0x04]`.
        (port::SUPERVISOR, 1) => data.first() != Some(&0x04),
        (port::PLATFORM, 0) => true,
        // Legacy emergency stop: localization generic channel, type 3.
        (port::LOCALIZATION, 1) => data.first() == Some(&3),
        _ => false,
    }
}

/// The answer to deliver for a request of `kind` that was sent more than once: a log block
/// creation answered EEXIST (or a deletion answered ENOENT) tells that an earlier copy was
/// applied, which is what crazyflie-lib asked for, so the errno becomes 0.
pub fn settle_repeated(kind: Kind, answer: &mut [u8]) {
    let errno = match kind {
        Kind::LogCreate => EEXIST,
        Kind::LogDelete => ENOENT,
        Kind::Plain | Kind::Motion => return,
    };
    if let [_, _, _, e] = answer
        && *e == errno
    {
        tracing::debug!(errno, "UDP link: a repeated log command found its first copy applied");
        *e = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(packet: &[u8]) -> AnswerKey {
        classify(packet).expect("a request").key
    }

    #[test]
    fn the_handshake_requests_are_keyed_by_what_their_answers_start_with() {
        // crtp.md §9, in crazyflie-lib's `00` header form and cflib's `11` form.
        for (request, answer) in [
            (&[0xD1, 0x00][..], &[0xD1, 0x00, 12][..]),
            (&[0xDD, 0x01], &[0xD1, 0x01, b'2', b'0']),
            (&[0x50, 0x03], &[0x5C, 0x03, 1, 0, 1, 2, 3, 4, 16, 128]),
            (&[0x20, 0x03], &[0x20, 0x03, 1, 0, 1, 2, 3, 4]),
            (&[0x40, 0x01], &[0x40, 0x01, 0]),
            (&[0x51, 0x05], &[0x51, 0x05, 0x00, 0x00]),
            (&[0x50, 0x02, 0x07, 0x01], &[0x50, 0x02, 0x07, 0x01, 0x08, b'p', 0, b'v', 0]),
            (&[0x21, 0x07, 0x00], &[0x21, 0x07, 0x00, 0x00, 0x01]),
            (&[0x22, 0x07, 0x00, 0x01], &[0x22, 0x07, 0x00, 0x01]),
            (&[0x51, 0x06, 0x03], &[0x51, 0x06, 0x03, 0x00]),
            (&[0x41, 0x02, 0x10, 0, 0, 0, 20], &[0x41, 0x02, 0x10, 0, 0, 0, 0, 9, 9]),
            (&[0x80, 0x07, 0x00], &[0x80, 0x07, 0x00, 0x00, 0x00]),
        ] {
            let k = key(request);
            assert!(k.matches(answer), "{request:02x?} vs {answer:02x?}");
        }
    }

    #[test]
    fn answers_to_other_requests_do_not_match() {
        assert!(!key(&[0x50, 0x02, 0x07, 0x00]).matches(&[0x50, 0x02, 0x08, 0x00, 0x08]), "another TOC item");
        assert!(!key(&[0x51, 0x06, 0x03]).matches(&[0x51, 0x06, 0x04, 0x00]), "another block");
        assert!(!key(&[0x51, 0x06, 0x03]).matches(&[0x51, 0x03, 0x03, 0x00]), "another command");
        assert!(!key(&[0x21, 0x07, 0x00]).matches(&[0x22, 0x07, 0x00, 0x01]), "write vs read");
        assert!(!key(&[0xD1, 0x00]).matches(&[0xD1, 0x01, b'2']), "firmware vs protocol version");
        assert!(!key(&[0xD1, 0x00]).matches(&[]), "empty");
        assert!(!key(&[0x80, 0x07]).matches(&[0xF3]), "a null");
    }

    #[test]
    fn what_has_no_answer_is_not_a_request() {
        for packet in [
            &[0x70, 0x07, 0, 0, 0, 0][..], // setpoint
            &[0x71, 0x00, 0, 0, 0, 0],     // notify setpoint stop
            &[0x61, 0x08, 0, 0, 0],        // external pose
            &[0x60, 0, 0, 0, 0],           // external position
            &[0x91, 0x01, 0x01],           // arm
            &[0x91, 0x03],                 // emergency stop
            &[0x90, 0x0C],                 // supervisor state query (bounded by crazyflie-lib)
            &[0xD0, 0x01, 0x01],           // legacy arm
            &[0xFF],                       // null
            &[0xF3],                       // CrazySim's connect byte: a null
            &[0xF0, 0x01],                 // echo
            &[0x00, b'x'],                 // console
            &[0x50],                       // no command byte
            &[],
        ] {
            assert_eq!(classify(packet), None, "{packet:02x?}");
        }
    }

    #[test]
    fn relative_and_unknown_high_level_commands_are_not_repeatable() {
        let takeoff = [0x80, 7, 0, 0, 0, 0x80, 0x3F, 0, 0, 0, 0, 1, 0, 0, 0, 0x40];
        assert!(classify(&takeoff).unwrap().repeatable);
        assert_eq!(classify(&takeoff).unwrap().kind, Kind::Motion);
        let mut goto = [0u8; 25];
        goto[..4].copy_from_slice(&[0x80, 12, 0, 0]);
        assert!(classify(&goto).unwrap().repeatable, "absolute go-to");
        goto[3] = 1;
        assert!(!classify(&goto).unwrap().repeatable, "relative go-to");
        assert!(!classify(&[0x80, 11, 0, 0, 0]).unwrap().repeatable, "spiral");
        assert!(!classify(&[0x80, 13, 0, 0, 1, 0, 0]).unwrap().repeatable, "relative yaw trajectory");
        assert!(!classify(&[0x80, 9, 0, 0, 0, 0, 0, 1]).unwrap().repeatable, "relative-height take-off");
        assert!(classify(&[0x80, 9, 0, 0, 0, 0, 0, 0]).unwrap().repeatable, "absolute-height take-off");
        assert!(!classify(&[0x80, 12, 0]).unwrap().repeatable, "too short to tell");
        assert!(!classify(&[0x80, 0x42]).unwrap().repeatable, "unknown command");
        assert_eq!(classify(&[0x80, 6, 1, 1, 0, 0, 0, 0, 0, 1]).unwrap().kind, Kind::Plain);
    }

    #[test]
    fn flight_commands_replace_pending_motion_but_keepalives_and_queries_do_not() {
        for packet in [
            &[0x70, 0x07][..],
            &[0x71, 0x00],
            &[0x80, 0x08],
            &[0x91, 0x03],
            &[0x91, 0x01, 0x00],
            &[0xD0, 0x01, 0x01],
            &[0x61, 0x03],
            &[0x30, 0, 0],
        ] {
            assert!(replaces_motion(packet), "{packet:02x?}");
        }
        for packet in [
            &[0x91, 0x04][..],
            &[0x90, 0x0C],
            &[0x61, 0x08],
            &[0x61, 0x04],
            &[0x51, 0x03, 0, 10],
            &[0xFF],
            &[],
        ] {
            assert!(!replaces_motion(packet), "{packet:02x?}");
        }
    }

    #[test]
    fn a_repeated_log_command_that_found_its_first_copy_applied_succeeds() {
        let mut create = [0x51, 0x06, 0x03, EEXIST];
        settle_repeated(Kind::LogCreate, &mut create);
        assert_eq!(create[3], 0);
        let mut delete = [0x51, 0x02, 0x03, ENOENT];
        settle_repeated(Kind::LogDelete, &mut delete);
        assert_eq!(delete[3], 0);
        let mut full = [0x51, 0x06, 0x03, 12];
        settle_repeated(Kind::LogCreate, &mut full);
        assert_eq!(full[3], 12, "ENOMEM is a real error");
        let mut other = [0x51, 0x06, 0x03, EEXIST];
        settle_repeated(Kind::Plain, &mut other);
        assert_eq!(other[3], EEXIST);
    }
}
