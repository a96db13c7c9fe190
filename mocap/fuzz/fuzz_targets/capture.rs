//! A pcap or pcapng capture, any bytes, through `Recording::from_capture`. Seeds:
//! `mocap/tests/fixtures/natnet-motive21/raw/traffic.pcapng`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpf_mocap::Recording;

mod replay;

fuzz_target!(|bytes: &[u8]| {
    replay::replay(bytes, "input.pcapng", Recording::from_capture);
});
