//! End-to-end tests: the `rpf` binary as a user runs it.

mod bounds;
mod check;
mod crowd;
mod eval;
mod mocap;
mod sim;
mod station;
mod train;

use std::path::Path;
use std::process::{Command, Output};

/// Runs `rpf` with `args` in the directory `cwd`.
pub fn rpf(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rpf")).current_dir(cwd).args(args).output().expect("the rpf binary runs")
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
