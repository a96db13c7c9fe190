//! The summary file (`--summary FILE.json`): the flight's figures, and the station's own
//! as `station`.

use crate::{Outcome, StationHealth};

#[derive(serde::Serialize)]
struct SummaryFile<'a> {
    #[serde(flatten)]
    summary: &'a rpf_station::summary::Summary,
    station: &'a StationHealth,
}

impl Outcome {
    /// The summary file's JSON, pretty-printed.
    pub fn summary_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(&SummaryFile { summary: &self.summary, station: &self.health })
    }
}
