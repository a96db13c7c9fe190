//! An MCAP file, any bytes, through `rpf_record::read_mocap`. Seeds: recordings of ours
//! (`rpf sim` writes them under `recordings/`; `record/tests/motive_record.rs` makes one).
#![no_main]

use libfuzzer_sys::fuzz_target;

mod replay;

fuzz_target!(|bytes: &[u8]| {
    replay::replay(bytes, "input.mcap", rpf_record::read_mocap);
});
