//! Any bytes decode to a packet or an error, never a panic; whatever decodes re-encodes
//! within the CRTP size limit and decodes again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpf_link::codec::{Downlink, MAX_PACKET, Uplink};

fuzz_target!(|bytes: &[u8]| {
    if let Ok(packet) = Uplink::decode(bytes) {
        let mut out = Vec::new();
        packet.encode(&mut out);
        assert!(out.len() <= MAX_PACKET);
        assert!(Uplink::decode(&out).is_ok());
    }
    if let Ok(packet) = Downlink::decode(bytes) {
        let mut out = Vec::new();
        packet.encode(&mut out);
        assert!(out.len() <= MAX_PACKET);
        assert!(Downlink::decode(&out).is_ok());
    }
});
