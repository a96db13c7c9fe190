//! What the MCAP reader's tests share: rpf-mocap's fixtures and an MCAP recording made from
//! them (moved from `mocap/tests/replay_support`).

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf_record::Recorder;

/// `mocap/tests/fixtures`: the real Motive datagrams and captures live with rpf-mocap.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mocap/tests/fixtures")
}

/// A valid MCAP recording of the real Motive 2.1 datagrams (SERVERINFO, MODELDEF, a frame).
pub fn mcap_fixture() -> Vec<u8> {
    let dir = fixtures().join("natnet-motive21");
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &Default::default()).unwrap();
    for (k, name) in
        ["serverinfo_packet_v3.bin", "modeldef_packet_v3.bin", "mocapframe_packet_v3.bin"].iter().enumerate()
    {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        rec.record_datagram(Duration::from_millis(1_000 + k as u64), &bytes).unwrap();
    }
    rec.finish().unwrap().into_inner()
}
