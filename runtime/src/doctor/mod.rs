//! What a lab checks before its first flight (`rpf doctor`), one [`Check`] per line: the
//! fleet file ([`fleet_check`]), the Crazyradios ([`radio_checks`]: present, and permitted to
//! this user), each drone ([`drone_checks`]: reachable, and its firmware), Motive
//! ([`motive_checks`]: answering, streaming at the fleet's rate, every drone's rigid body
//! present, named as the fleet says and standing at its start). A check that cannot run
//! because an earlier one failed says so ([`Status::Skip`]) rather than failing again.
//! Nothing here panics: the USB layer's panics are contained by rpf-link (`client::usb`).
//!
//! Here, beside the station loop, because the checks are rpf-link's, rpf-mocap's and the
//! fleet file's values judged on tokio; the binary only prints them.

mod bodies;
mod drones;
mod motive;
mod radios;
#[cfg(test)]
mod tests;

use std::path::Path;

use rpf_fleet::Fleet;

pub use bodies::body_checks;
pub use drones::drone_checks;
pub use motive::{motive_checks, rate_check};
pub use radios::radio_checks;

/// How a check came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// As the fleet file says.
    Ok,
    /// Worth knowing; the fleet can fly.
    Warn,
    /// Not as the fleet file says: fix it before flying.
    Fail,
    /// Not run, because what it needs failed (said on its own line).
    Skip,
}

/// One check's line.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// How it came out.
    pub status: Status,
    /// What was checked ("radio 0", "cf1", "Motive").
    pub what: String,
    /// What was found and, for a failure, what to do.
    pub detail: String,
}

impl Check {
    /// A check of `what` that came out `status`, with what was found.
    pub fn new(status: Status, what: impl Into<String>, detail: impl Into<String>) -> Self {
        Check { status, what: what.into(), detail: detail.into() }
    }
}

impl std::fmt::Display for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let word = match self.status {
            Status::Ok => "ok  ",
            Status::Warn => "warn",
            Status::Fail => "FAIL",
            Status::Skip => "skip",
        };
        // One line, whatever a library's message holds.
        let detail = self.detail.replace(['\n', '\r'], " ");
        write!(f, "{word} {}: {detail}", self.what)
    }
}

/// The fleet file at `path` checked: its line, and the fleet when it checks (every other
/// check needs it).
pub fn fleet_check(path: &Path) -> (Check, Option<Fleet>) {
    match rpf_fleet::check_file(path) {
        Err(e) => (Check::new(Status::Fail, "fleet", e.to_string()), None),
        Ok(checked) => match checked.fleet {
            Some(fleet) => {
                (Check::new(Status::Ok, "fleet", format!("{} checks", path.display())), Some(fleet))
            }
            None => {
                let n = checked.diagnostics.error_count();
                let detail = format!(
                    "{}: {n} error{}; `rpf check {0}` shows them",
                    path.display(),
                    if n == 1 { "" } else { "s" }
                );
                (Check::new(Status::Fail, "fleet", detail), None)
            }
        },
    }
}
