//! The recordings whose poses rpf replays, told apart by their extension: rpf's own MCAP
//! files (the NatNet datagrams, decoded again by [`crate::read_mocap`]), pcap and pcapng
//! captures of NatNet, and Motive's CSV exports (both read by rpf-mocap).

use std::path::{Path, PathBuf};

use rpf_mocap::{Recording, UpAxis};

use crate::RecordError;

/// Why a recording's poses could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PoseFileError {
    /// The extension is none of the recordings rpf reads.
    #[error("{}: not a recording rpf reads (.mcap, .pcap, .pcapng or .csv)", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
    },
    /// An MCAP file that could not be read.
    #[error("{}: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why (boxed: a `RecordError` is large, and this is the rare path).
        #[source]
        source: Box<RecordError>,
    },
    /// A capture or Motive CSV export that could not be read.
    #[error("{}: {source}", path.display())]
    Mocap {
        /// The file.
        path: PathBuf,
        /// rpf-mocap's reason.
        #[source]
        source: rpf_mocap::MocapError,
    },
}

/// Whether `path` names an MCAP file (`.mcap`, in any case): one that may be a flight
/// recording of rpf's, with the station's channels beside the poses.
pub fn is_mcap(path: &Path) -> bool {
    extension(path) == "mcap"
}

fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

/// The poses of the recording at `path`, read by its extension (`.mcap`, `.pcap`,
/// `.pcapng` or `.csv`, in any case) and turned Z-up from a stream of `up` axis.
pub fn read_poses(path: &Path, up: UpAxis) -> Result<Recording, PoseFileError> {
    let mocap = |source| PoseFileError::Mocap { path: path.to_owned(), source };
    match extension(path).as_str() {
        "mcap" => crate::read_mocap(path, up)
            .map_err(|source| PoseFileError::Mcap { path: path.to_owned(), source: Box::new(source) }),
        "pcap" | "pcapng" => Recording::from_capture(path, up).map_err(mocap),
        "csv" => Recording::from_motive_csv(path, up).map_err(mocap),
        _ => Err(PoseFileError::Unsupported { path: path.to_owned() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_of_another_kind_is_refused_naming_the_kinds_read() {
        let e = read_poses(Path::new("flight.bag"), UpAxis::Z).unwrap_err();
        assert_eq!(e.to_string(), "flight.bag: not a recording rpf reads (.mcap, .pcap, .pcapng or .csv)");
        assert!(is_mcap(Path::new("a/FLIGHT.MCAP")) && !is_mcap(Path::new("a.pcap")));
        let missing = read_poses(Path::new("/nonexistent/flight.pcapng"), UpAxis::Z).unwrap_err();
        assert!(matches!(missing, PoseFileError::Mocap { .. }), "{missing}");
        assert!(missing.to_string().starts_with("/nonexistent/flight.pcapng: "), "{missing}");
    }
}
