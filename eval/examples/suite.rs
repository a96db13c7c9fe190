//! `rpf eval` without the binary, for measuring while the rest of the workspace is in
//! flux: `cargo run --release -p rpf-eval --example suite -- OUT [--suite NAME]
//! [--seeds N] [--method M]... [SCENARIO]...`. Writes what `rpf eval` writes.

use rpf_eval::{Settings, Sweep};
use rpf_planner::{Gains, MethodName};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out =
        args.next().ok_or("usage: suite OUT [--suite NAME] [--seeds N] [--method M]... [SCENARIO]...")?;
    let mut settings = Settings {
        scenarios: Vec::new(),
        suite: None,
        methods: Vec::new(),
        seeds: None,
        policy: None,
        ppo_policy: None,
        gains: Gains::default(),
        shield: false,
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--suite" => settings.suite = Some(args.next().ok_or("--suite takes a name")?),
            "--seeds" => settings.seeds = Some(args.next().ok_or("--seeds takes a number")?.parse()?),
            "--method" => {
                settings.methods.push(args.next().ok_or("--method takes a name")?.parse::<MethodName>()?)
            }
            _ => settings.scenarios.push(a),
        }
    }
    let sweep = Sweep::new(&settings)?;
    let out = std::path::Path::new(&out);
    let records = sweep.run(out, |_| {})?;
    let written = sweep.write(out, &records, "cargo run --release -p rpf-eval --example suite")?;
    println!("{}", written.table);
    Ok(())
}
