//! An MCAP file, any bytes, through `Recording::from_mcap`. Seeds: recordings of ours
//! (`rpf sim` writes them under `recordings/`; `sim/tests/motive_record.rs` makes one).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpf_mocap::Recording;

mod replay;

fuzz_target!(|bytes: &[u8]| {
    replay::replay(bytes, "input.mcap", Recording::from_mcap);
});
