//! What the replay tests share: the fixtures' directory. (An MCAP recording made from them
//! is rpf-record's, in `record/tests/mocap_support`.)

use std::path::{Path, PathBuf};

/// `mocap/tests/fixtures`.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}
