//! End-to-end tests: the `rpf` binary as a user runs it.

mod anywhere;
mod bounds;
mod cflib;
mod check;
mod crowd;
mod determinism;
mod doctor;
mod eval;
mod export;
mod firmware;
mod fly_udp;
mod inputs;
mod link_stall;
mod live;
mod mocap;
mod onboard;
mod progress;
mod replay_glitch;
mod scripting;
mod signals;
mod sim;
mod soak;
mod station;
mod station_faults;
mod terminal;
mod train;
mod two_rooms;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `rpf` with `args` in the directory `cwd`.
pub fn rpf(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rpf")).current_dir(cwd).args(args).output().expect("the rpf binary runs")
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The repository's default fleet with each drone's `goal = G` line replaced by
/// `legs(G, START)` (its start's `[x, y]` text) and the policy named by its absolute path,
/// written to `dir/name`: the same fleet flying missions of many legs from any folder.
pub fn default_fleet_with_legs(dir: &Path, name: &str, legs: impl Fn(&str, &str) -> String) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("fleet.toml")).expect("the default fleet");
    let policy = root.join("models/rpf.onnx");
    let mut out = String::new();
    let mut start = String::new();
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("start = ") {
            start = rest.trim().to_owned();
        }
        match line.strip_prefix("goal = ") {
            Some(goal) => out += &legs(goal.trim(), &start),
            None if line.starts_with("policy = ") => {
                out += &format!("policy = {:?}\n", policy.display().to_string())
            }
            None => out += &format!("{line}\n"),
        }
    }
    let path = dir.join(name);
    std::fs::write(&path, out).expect("a temporary fleet file");
    path
}
