//! The binary's own bounded flags (rpf-flags has the parsers): durations up to the
//! station's ceiling, and `--speed`.

use rpf_flags::F64In;
pub use rpf_flags::{count, f64_above, f64_in};

/// The longest time any flag takes, s: a day (the station's own ceiling on durations,
/// `rpf_station::duration::MAX_SECONDS`).
pub const MAX_SECONDS: f64 = rpf_station::duration::MAX_SECONDS;

/// A number of seconds in `[0, MAX_SECONDS]`.
pub const fn seconds() -> F64In {
    rpf_flags::seconds(MAX_SECONDS)
}

/// The slowest and fastest `--speed` of a run in simulated time, × wall time.
pub const SPEEDS: F64In = f64_in(0.01, 1000.0);

/// `--speed`: `max` (as fast as the machine goes), or simulated seconds per wall second in
/// [`SPEEDS`].
pub fn pace(text: &str) -> Result<rpf::runtime::DryRunSpeed, String> {
    if text.trim().eq_ignore_ascii_case("max") {
        return Ok(rpf::runtime::DryRunSpeed::Max);
    }
    SPEEDS.check(text).map(rpf::runtime::DryRunSpeed::Times).map_err(|e| format!("{e}, or max"))
}
