//! Errors of this crate: one enum, variants naming what failed and where.

use std::net::SocketAddr;
use std::path::PathBuf;

/// Everything that can go wrong in rpf-mocap.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MocapError {
    /// A NatNet datagram did not decode. `id` is the message id from its header (if it had
    /// one); the inner error names the byte offset.
    #[error("NatNet message {id:?} ({len} bytes) does not decode: {source}")]
    Decode {
        /// Message id from the 4-byte header, `None` for a datagram shorter than the header.
        id: Option<u16>,
        /// Datagram length in bytes.
        len: usize,
        /// The wire-level error, with its byte offset.
        #[source]
        source: natnet::Error,
    },
    /// A frame arrived before SERVERINFO told us which bitstream version to decode it with.
    #[error("frame before SERVERINFO: the bitstream version is not known yet")]
    VersionUnknown,
    /// The server speaks a NatNet version this crate cannot decode (3.0–4.1 are supported).
    #[error("server speaks NatNet {0}; supported are 3.0, 3.1, 4.0 and 4.1")]
    UnsupportedVersion(natnet::Version),
    /// Encoding a datagram for the simulated Motive failed (a value outside the wire limits).
    #[error("encoding NatNet message failed: {0}")]
    Encode(#[source] natnet::Error),
    /// A socket operation failed.
    #[error("{what} on {addr}: {source}")]
    Socket {
        /// The operation ("bind", "join multicast group 239.255.42.99 on 127.0.0.1", …).
        what: String,
        /// The local or remote address involved.
        addr: SocketAddr,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// No SERVERINFO answered our NAT_CONNECT in time.
    #[error("no answer from NatNet server {server} within {waited_ms} ms")]
    ConnectTimeout {
        /// The server's command address.
        server: SocketAddr,
        /// How long we waited.
        waited_ms: u64,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A pcap/pcapng capture could not be read.
    #[error("capture {path}: {reason}")]
    Capture {
        /// The capture file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A capture (pcap or pcapng) holds a record or value that cannot be replayed: a
    /// timestamp no capture can hold. (An MCAP record the mcap crate would panic on is
    /// rpf-record's `RecordError::Malformed`, with the same text.)
    #[error("{path}: byte {offset}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record or packet in the file.
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A Motive CSV export could not be read.
    #[error("{path}:{line}: {reason}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with that line.
        reason: String,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
}

impl MocapError {
    /// Wraps a natnet decode error with the datagram's id and length.
    pub(crate) fn decode(datagram: &[u8], source: natnet::Error) -> Self {
        let id = natnet::MessageHeader::parse(datagram).ok().map(|h| h.message_id);
        Self::Decode { id, len: datagram.len(), source }
    }
}
