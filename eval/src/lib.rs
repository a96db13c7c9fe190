//! `rpf eval` as a library: every scenario (or family) × method × seed on the paper's
//! kinematic world (rpf-kinematic), into `results.json` (one [`Record`] per run), `results.md` (a
//! table per scenario × method, then one per family) and one trajectory SVG per scenario ×
//! method (drawn by rpf-plot).
//!
//! [`Settings`] say what to run; [`Sweep::new`] checks them, lays out every run and loads
//! the policies, so that bad input is refused before the first run; [`Sweep::run`] runs
//! them, telling a [`SweepProgress`] callback of each step; [`Sweep::write`] writes the results.
//! Methods are built by rpf-planner's [`rpf_planner::MethodBuilder`], as the station builds
//! them; each run is also scored with the paper's reward (rpf-kinematic's, the one
//! `rpf train` pays), so this crate depends on nothing of training.
//!
//! What this crate does not do: no command line, no progress bar and no printing (the `rpf`
//! binary does those); it reads scenario and policy files and writes into the output folder
//! only.
//!
//! ```no_run
//! use rpf_eval::{Settings, Sweep};
//! use rpf_planner::{Gains, MethodName};
//!
//! let settings = Settings {
//!     scenarios: vec!["circle-8-r3".into()],
//!     suite: None,
//!     methods: vec![MethodName::Apf, MethodName::Orca],
//!     seeds: Some(3),
//!     policy: None,
//!     ppo_policy: None,
//!     gains: Gains::default(),
//!     shield: false,
//! };
//! let sweep = Sweep::new(&settings)?;
//! let out = std::path::Path::new("out/eval");
//! let records = sweep.run(out, |_| {})?;
//! let written = sweep.write(out, &records, "rpf eval --scenario circle-8-r3")?;
//! println!("{}", written.table);
//! # Ok::<(), rpf_eval::EvalError>(())
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

/// `rpf eval`'s flags (the `clap` feature).
#[cfg(feature = "clap")]
pub mod args;
mod error;
mod planners;
mod plot;
mod report;
mod sweep;

pub use error::EvalError;
pub use report::Record;
pub use sweep::{
    DEFAULT_SEEDS, MAX_SEEDS, Settings, Sweep, SweepProgress, Written, check_correlation, check_seeds,
};

#[cfg(test)]
mod tests;
