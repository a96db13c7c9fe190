//! A number typed on the command line for a simulated fault or scene, within a closed
//! range, and why not in the words the binary's own flag bounds use (`[0, 86400]`), so a
//! time inside a spec like `--occlude cf2:5-7` is refused as a plain `--duration` is.
//!
//! Here, not in the binary, because the specs that hold such numbers are parsed next to
//! what they configure ([`crate::dryrun::fault_spec`], [`crate::motive::spec`]).

/// The longest time a spec may name, s: a day. The same ceiling as the station's on every
/// duration it makes (`rpf_station::duration::MAX_SECONDS`, which this crate may not
/// depend on), so a spec's time never overflows a `Duration` or an `Instant`.
pub const MAX_SECONDS: f64 = 86_400.0;

/// Why a number's text was refused; the range is shown as `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RangeError {
    /// The text is not a number at all.
    #[error("not a number; expected one in [{min}, {max}]")]
    NotANumber {
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
    /// A number, but not finite or outside the range.
    #[error("must lie in [{min}, {max}]")]
    OutOfRange {
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
}

/// `text` (surrounding blanks ignored) as a finite number in `[min, max]`.
pub fn in_range(text: &str, min: f64, max: f64) -> Result<f64, RangeError> {
    let v: f64 = text.trim().parse().map_err(|_| RangeError::NotANumber { min, max })?;
    if v.is_finite() && v >= min && v <= max { Ok(v) } else { Err(RangeError::OutOfRange { min, max }) }
}

/// `text` as seconds in `[0, MAX_SECONDS]`.
pub fn seconds(text: &str) -> Result<f64, RangeError> {
    in_range(text, 0.0, MAX_SECONDS)
}

/// `text` as a share in `[0, 1]` (a probability, a battery's charge).
pub fn unit(text: &str) -> Result<f64, RangeError> {
    in_range(text, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_range_and_the_reasons_for_the_others() {
        assert_eq!(seconds(" 86400 "), Ok(86_400.0));
        assert_eq!(unit("0.25"), Ok(0.25));
        assert_eq!(seconds("x").unwrap_err().to_string(), "not a number; expected one in [0, 86400]");
        for bad in ["1e300", "-0.5", "inf", "NaN", "86400.5"] {
            assert_eq!(seconds(bad).unwrap_err().to_string(), "must lie in [0, 86400]", "{bad}");
        }
        assert_eq!(unit("1.5").unwrap_err().to_string(), "must lie in [0, 1]");
    }
}
