//! A flight recording as CSV files for spreadsheets, MATLAB and pandas (`rpf export --csv`):
//! for each drone of the recorded fleet a folder `DIR/<drone>/` with `poses.csv` (every mocap
//! frame given, as [`crate::read_mocap`] decodes them again from the recorded datagrams),
//! `setpoints.csv` and `events.csv`; and `DIR/events.csv` with every event, fleet-wide ones
//! included. Times are station seconds (`t_s`, the recording's clock origin at 0), as in the
//! recording's own channels; numbers are Rust's shortest round-trip form, so each reads back
//! to the recorded `f64`. docs/recording.md describes the columns.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf_mocap::PoseFrame;
use rpf_station::{Drone, Fleet, RigidBody};

use crate::{FlightRecord, RecordedEvent};

/// What [`export_csv`] wrote.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct CsvExport {
    /// Pose rows, over all drones.
    pub poses: usize,
    /// Setpoint rows.
    pub setpoints: usize,
    /// Event rows of `events.csv`.
    pub events: usize,
    /// Drones (folders).
    pub drones: usize,
}

/// Why the CSV files could not be written. Every variant names the file or folder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CsvExportError {
    /// A folder could not be created.
    #[error("creating {}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be created, or a row not written to it.
    #[error("{} {}", if *creating { "creating" } else { "writing" }, path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Whether the file was being created (else written).
        creating: bool,
        /// The csv crate's reason, with the OS error inside.
        #[source]
        source: csv::Error,
    },
    /// A file could not be flushed to the OS.
    #[error("writing {}", path.display())]
    Flush {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
}

/// Writes the CSV files of `record` (whose fleet file is `fleet`, and whose mocap frames,
/// decoded from its datagrams, are `frames`) into `dir`, created if need be.
pub fn export_csv(
    record: &FlightRecord,
    fleet: &Fleet,
    frames: &[PoseFrame],
    dir: &Path,
) -> Result<CsvExport, CsvExportError> {
    let origin = record.clock_origin.or_else(|| frames.first().map(|f| f.received)).unwrap_or_default();
    create_dir(dir)?;
    let mut out = CsvExport::default();
    for (index, drone) in fleet.drones.iter().enumerate() {
        let folder = dir.join(&drone.name);
        create_dir(&folder)?;
        out.poses += write_poses(&folder.join("poses.csv"), drone, frames, origin)?;
        out.setpoints += write_setpoints(&folder.join("setpoints.csv"), record, index)?;
        let mine: Vec<&RecordedEvent> =
            record.events.iter().filter(|e| e.drone.as_deref() == Some(drone.name.as_str())).collect();
        write_events(&folder.join("events.csv"), &mine)?;
        out.drones += 1;
    }
    let all: Vec<&RecordedEvent> = record.events.iter().collect();
    out.events = write_events(&dir.join("events.csv"), &all)?;
    Ok(out)
}

fn create_dir(path: &Path) -> Result<(), CsvExportError> {
    std::fs::create_dir_all(path).map_err(|source| CsvExportError::Folder { path: path.to_owned(), source })
}

/// A CSV file at `path` with its header row written.
struct Table<'a> {
    path: &'a Path,
    writer: csv::Writer<std::fs::File>,
}

impl<'a> Table<'a> {
    fn create<const N: usize>(path: &'a Path, header: [&str; N]) -> Result<Self, CsvExportError> {
        let writer = csv::Writer::from_path(path).map_err(|source| CsvExportError::Csv {
            path: path.to_owned(),
            creating: true,
            source,
        })?;
        let mut table = Table { path, writer };
        table.row(header)?;
        Ok(table)
    }

    fn row<I: IntoIterator<Item = T>, T: AsRef<[u8]>>(&mut self, row: I) -> Result<(), CsvExportError> {
        self.writer.write_record(row).map_err(|source| CsvExportError::Csv {
            path: self.path.to_owned(),
            creating: false,
            source,
        })
    }

    fn finish(mut self) -> Result<(), CsvExportError> {
        self.writer.flush().map_err(|source| CsvExportError::Flush { path: self.path.to_owned(), source })
    }
}

/// Whether `body` (id, name) is the drone's rigid body, as the station matches them.
fn is_body_of(drone: &Drone, id: i32, name: Option<&str>) -> bool {
    match &drone.rigid_body {
        RigidBody::Name(n) => name == Some(n.as_str()),
        RigidBody::Id(i) => id == *i,
    }
}

/// Seconds of station time at receive time `at`.
fn station_s(at: Duration, origin: Duration) -> f64 {
    if at >= origin { (at - origin).as_secs_f64() } else { -(origin - at).as_secs_f64() }
}

fn write_poses(
    path: &Path,
    drone: &Drone,
    frames: &[PoseFrame],
    origin: Duration,
) -> Result<usize, CsvExportError> {
    let mut t =
        Table::create(path, ["t_s", "frame", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "tracked"])?;
    let mut rows = 0;
    for f in frames {
        let Some(b) = f.bodies.iter().find(|b| is_body_of(drone, b.id, b.name.as_deref())) else { continue };
        let [x, y, z] = b.position;
        let [qx, qy, qz, qw] = b.orientation;
        t.row([
            format!("{:.6}", station_s(f.received, origin)),
            f.frame_number.to_string(),
            x.to_string(),
            y.to_string(),
            z.to_string(),
            qx.to_string(),
            qy.to_string(),
            qz.to_string(),
            qw.to_string(),
            u8::from(b.valid).to_string(),
        ])?;
        rows += 1;
    }
    t.finish()?;
    Ok(rows)
}

fn write_setpoints(path: &Path, record: &FlightRecord, drone: usize) -> Result<usize, CsvExportError> {
    let mut t = Table::create(path, ["t_s", "kind", "x_m", "y_m", "z_m", "yaw_rad"])?;
    let mut rows = 0;
    for s in record.setpoints.iter().filter(|s| s.drone == drone) {
        let [x, y, z] = s.position;
        let kind = if s.hold { "hold" } else { "fly" };
        t.row([
            s.t.to_string(),
            kind.to_owned(),
            x.to_string(),
            y.to_string(),
            z.to_string(),
            s.yaw.to_string(),
        ])?;
        rows += 1;
    }
    t.finish()?;
    Ok(rows)
}

fn write_events(path: &Path, events: &[&RecordedEvent]) -> Result<usize, CsvExportError> {
    let mut t = Table::create(path, ["t_s", "kind", "drone", "text"])?;
    for ev in events {
        t.row([ev.t.to_string(), ev.kind.clone(), ev.drone.clone().unwrap_or_default(), ev.text.clone()])?;
    }
    t.finish()?;
    Ok(events.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet() -> Fleet {
        Fleet::from_toml(include_str!("../../fleet.toml"), "fleet.toml").unwrap()
    }

    #[test]
    fn every_drone_gets_its_folder_with_headers_even_with_nothing_recorded() {
        let dir = tempfile::tempdir().unwrap();
        let fleet = fleet();
        let out = dir.path().join("csv");
        let e = export_csv(&FlightRecord::default(), &fleet, &[], &out).unwrap();
        assert_eq!(e, CsvExport { drones: fleet.drones.len(), ..CsvExport::default() });
        let poses = std::fs::read_to_string(out.join(&fleet.drones[0].name).join("poses.csv")).unwrap();
        assert_eq!(poses, "t_s,frame,x_m,y_m,z_m,qx,qy,qz,qw,tracked\n");
        assert_eq!(std::fs::read_to_string(out.join("events.csv")).unwrap(), "t_s,kind,drone,text\n");
    }

    #[test]
    fn a_folder_that_cannot_be_made_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("taken");
        std::fs::write(&file, "").unwrap();
        let e = export_csv(&FlightRecord::default(), &fleet(), &[], &file.join("csv")).unwrap_err();
        assert!(matches!(e, CsvExportError::Folder { .. }), "{e}");
        assert_eq!(e.to_string(), format!("creating {}", file.join("csv").display()));
    }
}
