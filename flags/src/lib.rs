//! Every number on the command line is bounded where it comes in: clap value parsers with
//! ranges, so a value out of range is clap's usage error (exit code 2) naming the flag and
//! the range, before anything runs, and no flag can reach a conversion that panics
//! (`Duration::from_secs_f64(1e300)`, a capacity overflow).
//!
//! One crate, because the flags live beside the settings they fill (rpf-train's,
//! rpf-sim's faults and simulated Motive, rpf-mocap's client) and the binary's own: each
//! of them bounds its numbers the same way, with the same wording.
#![forbid(unsafe_code)]

use std::ffi::OsStr;

use clap::builder::TypedValueParser;

/// A finite number in a closed range, or above `min` when the range is open below.
#[derive(Clone, Copy, Debug)]
pub struct F64In {
    min: f64,
    max: f64,
    open_below: bool,
}

/// A finite number in `[min, max]`.
pub const fn f64_in(min: f64, max: f64) -> F64In {
    F64In { min, max, open_below: false }
}

/// A finite number in `(min, max]`.
pub const fn f64_above(min: f64, max: f64) -> F64In {
    F64In { min, max, open_below: true }
}

/// A number of seconds in `[0, max_s]`: every crate with a time flag has a ceiling on
/// durations (a day, for the station's and the simulated lab's), which it passes here.
pub const fn seconds(max_s: f64) -> F64In {
    f64_in(0.0, max_s)
}

/// A probability, `[0, 1]`.
pub const fn probability() -> F64In {
    f64_in(0.0, 1.0)
}

impl F64In {
    /// `text` as a number in range, or why not.
    pub fn check(&self, text: &str) -> Result<f64, String> {
        let range = if self.open_below {
            format!("({}, {}]", self.min, self.max)
        } else {
            format!("[{}, {}]", self.min, self.max)
        };
        let v: f64 = text.trim().parse().map_err(|_| format!("not a number; expected one in {range}"))?;
        let above_min = if self.open_below { v > self.min } else { v >= self.min };
        if v.is_finite() && above_min && v <= self.max { Ok(v) } else { Err(format!("must lie in {range}")) }
    }
}

impl TypedValueParser for F64In {
    type Value = f64;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<f64, clap::Error> {
        // clap's own function parser renders "invalid value 'V' for '--FLAG': why".
        let range = *self;
        let check = move |s: &str| range.check(s);
        check.parse_ref(cmd, arg, value)
    }
}

/// A finite number in `[min, max]`, as an `f32`.
pub fn f32_in(min: f64, max: f64) -> impl TypedValueParser<Value = f32> {
    f64_in(min, max).map(|v| v as f32)
}

/// A count in `[min, max]`, as a `usize` (the bound keeps allocations sane).
pub fn count(min: u64, max: u64) -> impl TypedValueParser<Value = usize> {
    clap::value_parser!(u64).range(min..=max).map(|v| usize::try_from(v).unwrap_or(usize::MAX))
}

/// `args` parsed as a command of `A`'s flags and `command`'s own (which may define an
/// argument that `A`'s flags require): how a crate checks the flags it owns without the
/// binary, as clap would parse them once flattened into a subcommand.
pub fn parse_in<A: clap::Args + clap::FromArgMatches>(
    command: clap::Command,
    args: &[&str],
) -> Result<A, clap::Error> {
    let mut matches =
        A::augment_args(command).try_get_matches_from(std::iter::once("rpf").chain(args.iter().copied()))?;
    A::from_arg_matches_mut(&mut matches)
}

/// [`parse_in`] a command with no flags of its own.
pub fn parse<A: clap::Args + clap::FromArgMatches>(args: &[&str]) -> Result<A, clap::Error> {
    parse_in(clap::Command::new("rpf"), args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use clap::error::ErrorKind;

    #[derive(Debug, Parser)]
    struct T {
        #[arg(long, value_parser = f64_above(0.0, 20.0))]
        speed: Option<f64>,
        #[arg(long, value_parser = seconds(86_400.0))]
        time: Option<f64>,
        #[arg(long, value_parser = count(1, 1000))]
        n: Option<usize>,
    }

    fn parse(args: &[&str]) -> Result<T, clap::Error> {
        T::try_parse_from(std::iter::once("t").chain(args.iter().copied()))
    }

    #[test]
    fn numbers_out_of_range_are_usage_errors_naming_the_range() {
        assert_eq!(parse(&["--speed", "4"]).unwrap().speed, Some(4.0));
        assert_eq!(parse(&["--speed", "20"]).unwrap().speed, Some(20.0));
        for bad in ["1e-300x", "0", "-1", "20.5", "inf", "NaN", "1e300"] {
            let e = parse(&[&format!("--speed={bad}")]).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::ValueValidation, "{bad}");
            assert_eq!(e.exit_code(), 2);
            let text = e.to_string();
            assert!(text.contains("--speed") && text.contains("(0, 20]"), "{bad}: {text}");
        }
        assert!(parse(&["--time", "86400"]).is_ok());
        for bad in ["1e300", "-0.5", "inf"] {
            let e = parse(&[&format!("--time={bad}")]).unwrap_err();
            assert!(e.to_string().contains("[0, 86400]"), "{bad}: {e}");
        }
        assert_eq!(parse(&["--n", "1000"]).unwrap().n, Some(1000));
        for bad in ["0", "1001", "18446744073709551615", "1e11", "-3"] {
            assert_eq!(parse(&[&format!("--n={bad}")]).unwrap_err().exit_code(), 2, "{bad}");
        }
    }

    #[test]
    fn the_bare_check_says_why() {
        assert_eq!(f64_above(0.0, 1.0).check("1e-300"), Ok(1e-300));
        assert_eq!(f64_in(0.01, 20.0).check("1e-300"), Err("must lie in [0.01, 20]".into()));
        assert!(probability().check("1.5").is_err());
        assert!(probability().check("x").unwrap_err().starts_with("not a number"));
    }
}
