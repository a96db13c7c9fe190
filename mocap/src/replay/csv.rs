//! Replaying Motive's CSV take export (File → Export Tracking Data → CSV).
//!
//! Layout (docs.optitrack.com, "Data Export: CSV"; format version 1.2x): row 1 is metadata as
//! key, value pairs (`Rotation Type`, `Length Units`, …); then header rows labelled `Type`,
//! `Name` and `ID` (label in the first or second column), a row of data kinds (`Rotation`,
//! `Position`, `Mean Marker Error`), and the `Frame, Time (Seconds), X, Y, Z, W, …` row; one
//! row per frame follows, with empty cells where a body was not tracked. Only `Rigid Body`
//! columns are read (markers are not poses). No real export was available to test against:
//! the test file follows the documented layout.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use super::Recording;
use crate::{BodyPose, MocapError, PoseFrame, UpAxis};

/// Column indices of one rigid body.
#[derive(Debug, Default, Clone)]
struct BodyColumns {
    id: i32,
    name: Arc<str>,
    rotation: [Option<usize>; 4],
    position: [Option<usize>; 3],
    error: Option<usize>,
}

impl Recording {
    /// Reads a Motive CSV export. Times come from `Time (Seconds)` (also used as receive
    /// times for pacing); `up_axis` is the export's (Motive's default is Y-up).
    pub fn from_motive_csv(path: &Path, up_axis: UpAxis) -> Result<Self, MocapError> {
        let bad = |line: u64, reason: String| MocapError::Csv {
            path: path.to_path_buf(),
            line: usize::try_from(line).unwrap_or(usize::MAX),
            reason,
        };
        // Streamed row by row; a FIFO or a device is refused before it is opened.
        let (file, _) = rpf_files::open_regular(path).map_err(|e| bad(0, e.to_string()))?;
        let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(file);
        let mut rows: Vec<(u64, csv::StringRecord)> = Vec::new();
        let mut frame_row = None;
        for record in reader.records() {
            let record = record.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
            let line = record.position().map_or(0, |p| p.line());
            let is_frame_header = record.get(0).is_some_and(|c| c.trim() == "Frame");
            rows.push((line, record));
            if is_frame_header {
                frame_row = Some(rows.len() - 1);
                break;
            }
        }
        let frame_row = frame_row.ok_or_else(|| bad(0, "no `Frame, Time (Seconds), …` header row".into()))?;
        let meta = &rows[0].1;
        let setting = |key: &str| {
            let i = meta.iter().position(|c| c.trim() == key)?;
            meta.get(i + 1).map(str::trim)
        };
        if let Some(rot) = setting("Rotation Type")
            && rot != "Quaternion"
        {
            return Err(bad(
                rows[0].0,
                format!("Rotation Type {rot}: export with Rotation Type = Quaternion"),
            ));
        }
        let scale = match setting("Length Units") {
            None | Some("Meters") => 1.0,
            Some("Millimeters") => 0.001,
            Some("Centimeters") => 0.01,
            Some(other) => return Err(bad(rows[0].0, format!("Length Units {other} not understood"))),
        };
        let labelled = |label: &str| {
            rows[..frame_row]
                .iter()
                .find(|(_, r)| (0..2).any(|i| r.get(i).is_some_and(|c| c.trim() == label)))
                .map(|(_, r)| r)
                .ok_or_else(|| bad(rows[frame_row].0, format!("no `{label}` header row")))
        };
        let (types, names, ids) = (labelled("Type")?, labelled("Name")?, labelled("ID")?);
        let kinds = &rows[frame_row.checked_sub(1).ok_or_else(|| bad(0, "no data-kind row".into()))?].1;
        let axes = &rows[frame_row].1;
        let bodies = body_columns(types, names, ids, kinds, axes);
        if bodies.is_empty() {
            return Err(bad(rows[frame_row].0, "no Rigid Body columns".into()));
        }

        let mut frames = VecDeque::new();
        for record in reader.records() {
            let record = record.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
            let line = record.position().map_or(0, |p| p.line());
            if record.iter().all(|c| c.trim().is_empty()) {
                continue;
            }
            let row = Row { record: &record, scale, up_axis };
            frames.push_back(row.frame(&bodies).map_err(|reason| bad(line, reason))?);
        }
        Ok(Self { frames, counters: Default::default(), truncated: None })
    }
}

/// The longest take replayed, s: a day. Motive's `Time (Seconds)` counts from the start of
/// the take (minutes to hours in a lab); a time beyond this is a corrupt cell, and it would
/// become a receive time the replay waits for.
pub const MAX_TAKE_S: f64 = 86_400.0;

/// Largest magnitude of a unit quaternion's component as exported (Motive writes six
/// decimals, so rounding stays far below this).
const MAX_QUATERNION_COMPONENT: f64 = 1.001;

/// One data row of the export, with what it needs to become a frame.
struct Row<'a> {
    record: &'a csv::StringRecord,
    scale: f64,
    up_axis: UpAxis,
}

impl Row<'_> {
    /// Cell `i` as a number: `None` when empty, an error naming the column when it is not a
    /// finite number (Rust parses `NaN` and `inf`; Motive never writes them).
    fn number(&self, i: usize) -> Result<Option<f64>, String> {
        match self.record.get(i).map(str::trim) {
            None | Some("") => Ok(None),
            Some(c) => match c.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                Ok(_) => Err(format!("column {}: `{c}` is not a finite number", i + 1)),
                Err(_) => Err(format!("column {}: `{c}` is not a number", i + 1)),
            },
        }
    }

    /// The frame of this row, every number range-checked where it comes in.
    fn frame(&self, bodies: &[BodyColumns]) -> Result<PoseFrame, String> {
        let number = self.number(0)?.ok_or("no frame number")?;
        if !(number.fract() == 0.0 && (0.0..=f64::from(i32::MAX)).contains(&number)) {
            return Err(format!(
                "column 1: frame number {number} is not a whole number from 0 to {}",
                i32::MAX
            ));
        }
        let time = self.number(1)?.ok_or("no time")?;
        if !(0.0..=MAX_TAKE_S).contains(&time) {
            return Err(format!("column 2: time {time} s is outside 0 to {MAX_TAKE_S} s (a day)"));
        }
        let bodies = bodies.iter().map(|b| self.body(b)).collect::<Result<Vec<_>, _>>()?;
        Ok(PoseFrame {
            frame_number: number as i32,
            timestamp: time,
            mid_exposure: Some(time),
            server_latency: None,
            // Within [0, MAX_TAKE_S]: the conversion cannot fail.
            received: Duration::try_from_secs_f64(time).unwrap_or(Duration::ZERO),
            models_changed: false,
            bodies,
        })
    }

    /// One body's pose. Positions must stay finite in metres as `f32`; how far from the
    /// arena is plausible is the station's to judge (it knows the arena), so a finite
    /// glitch of 1e25 m passes here and is refused there (docs/mocap.md).
    fn body(&self, b: &BodyColumns) -> Result<BodyPose, String> {
        let mut position = [0f32; 3];
        let mut orientation = [0f32; 4];
        let mut valid = true;
        for (out, col) in position.iter_mut().zip(b.position) {
            match col.map(|i| self.number(i)).transpose()?.flatten() {
                Some(v) => *out = metres(v * self.scale, col)?,
                None => valid = false,
            }
        }
        for (out, col) in orientation.iter_mut().zip(b.rotation) {
            match col.map(|i| self.number(i)).transpose()?.flatten() {
                Some(v) if v.abs() <= MAX_QUATERNION_COMPONENT => *out = v as f32,
                Some(v) => return Err(format!("column {}: {v} is not a quaternion component", column(col))),
                None => valid = false,
            }
        }
        let norm = orientation.iter().map(|c| c * c).sum::<f32>().sqrt();
        valid &= norm > 0.5;
        if valid {
            orientation = orientation.map(|c| c / norm);
        }
        let error = b.error.map(|i| self.number(i)).transpose()?.flatten().unwrap_or(0.0) * self.scale;
        Ok(BodyPose {
            id: b.id,
            name: Some(b.name.clone()),
            position: self.up_axis.position(position),
            orientation: self.up_axis.orientation(orientation),
            valid,
            mean_marker_error: metres(error, b.error)?,
        })
    }
}

/// The 1-based column number of an optional column index, for messages.
fn column(col: Option<usize>) -> usize {
    col.map_or(0, |i| i + 1)
}

/// `m` metres as `f32`, refused if it does not fit (beyond 3.4e38 m).
fn metres(m: f64, col: Option<usize>) -> Result<f32, String> {
    let v = m as f32;
    if v.is_finite() { Ok(v) } else { Err(format!("column {}: {m} m does not fit in a pose", column(col))) }
}

fn body_columns(
    types: &csv::StringRecord,
    names: &csv::StringRecord,
    ids: &csv::StringRecord,
    kinds: &csv::StringRecord,
    axes: &csv::StringRecord,
) -> Vec<BodyColumns> {
    let mut bodies: Vec<BodyColumns> = Vec::new();
    for col in 2..types.len() {
        if types.get(col).map(str::trim) != Some("Rigid Body") {
            continue;
        }
        let name = names.get(col).unwrap_or("").trim();
        let index = match bodies.iter().position(|b| &*b.name == name) {
            Some(i) => i,
            None => {
                let next = i32::try_from(bodies.len() + 1).unwrap_or(i32::MAX);
                let id = ids.get(col).and_then(|c| c.trim().parse().ok()).unwrap_or(next);
                bodies.push(BodyColumns { id, name: Arc::from(name), ..BodyColumns::default() });
                bodies.len() - 1
            }
        };
        let body = &mut bodies[index];
        let axis = axes.get(col).map(str::trim);
        match (kinds.get(col).map(str::trim), axis) {
            (Some("Rotation"), Some(a)) => {
                if let Some(i) = ["X", "Y", "Z", "W"].iter().position(|x| *x == a) {
                    body.rotation[i] = Some(col);
                }
            }
            (Some("Position"), Some(a)) => {
                if let Some(i) = ["X", "Y", "Z"].iter().position(|x| *x == a) {
                    body.position[i] = Some(col);
                }
            }
            (Some("Mean Marker Error"), _) => body.error = Some(col),
            _ => {}
        }
    }
    bodies.retain(|b| b.rotation.iter().all(Option::is_some) && b.position.iter().all(Option::is_some));
    bodies
}
