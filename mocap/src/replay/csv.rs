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
use crate::{BodyPose, Error, PoseFrame, UpAxis};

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
    pub fn from_motive_csv(path: &Path, up_axis: UpAxis) -> Result<Self, Error> {
        let bad =
            |line: u64, reason: String| Error::Csv { path: path.to_path_buf(), line: line as usize, reason };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_path(path)
            .map_err(|e| bad(0, e.to_string()))?;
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
            let number = |i: usize| -> Result<Option<f64>, Error> {
                match record.get(i).map(str::trim) {
                    None | Some("") => Ok(None),
                    Some(c) => c
                        .parse()
                        .map(Some)
                        .map_err(|_| bad(line, format!("column {}: `{c}` is not a number", i + 1))),
                }
            };
            let frame_number = number(0)?.ok_or_else(|| bad(line, "no frame number".into()))? as i32;
            let time = number(1)?.ok_or_else(|| bad(line, "no time".into()))?;
            if !(time.is_finite() && time >= 0.0) {
                return Err(bad(line, format!("time {time} s")));
            }
            let mut poses = Vec::with_capacity(bodies.len());
            for b in &bodies {
                let mut position = [0f32; 3];
                let mut orientation = [0f32; 4];
                let mut valid = true;
                for (out, col) in position.iter_mut().zip(b.position) {
                    match col.map(&number).transpose()?.flatten() {
                        Some(v) => *out = (v * scale) as f32,
                        None => valid = false,
                    }
                }
                for (out, col) in orientation.iter_mut().zip(b.rotation) {
                    match col.map(&number).transpose()?.flatten() {
                        Some(v) => *out = v as f32,
                        None => valid = false,
                    }
                }
                let norm = orientation.iter().map(|c| c * c).sum::<f32>().sqrt();
                valid &= norm > 0.5;
                if valid {
                    orientation = orientation.map(|c| c / norm);
                }
                let error = b.error.map(&number).transpose()?.flatten().unwrap_or(0.0) * scale;
                poses.push(BodyPose {
                    id: b.id,
                    name: Some(b.name.clone()),
                    position: up_axis.position(position),
                    orientation: up_axis.orientation(orientation),
                    valid,
                    mean_marker_error: error as f32,
                });
            }
            frames.push_back(PoseFrame {
                frame_number,
                timestamp: time,
                mid_exposure: Some(time),
                server_latency: None,
                received: Duration::from_secs_f64(time),
                models_changed: false,
                bodies: poses,
            });
        }
        Ok(Self { frames, counters: Default::default(), truncated: None })
    }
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
                let id = ids.get(col).and_then(|c| c.trim().parse().ok()).unwrap_or(bodies.len() as i32 + 1);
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
