//! A Motive CSV take export, any bytes, through `Recording::from_motive_csv`. Seeds:
//! `mocap/tests/fixtures/motive-csv/take.csv`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpf_mocap::Recording;

mod replay;

fuzz_target!(|bytes: &[u8]| {
    replay::replay(bytes, "input.csv", Recording::from_motive_csv);
});
