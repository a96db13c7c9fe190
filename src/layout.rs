//! `rpf layout [FLEET]`: the Foxglove layout of the live view (and of recordings) for one
//! fleet, as rpf-live makes it (`rpf_live::layout`), on standard output or in a file. The
//! shipped `layouts/rpf-live.json` is this command's output for the repository's
//! `fleet.toml` (a test keeps them equal).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use rpf::runtime::{errln, outln};

/// Arguments of `rpf layout`.
#[derive(Debug, clap::Args)]
pub struct LayoutArgs {
    /// The fleet file.
    #[arg(default_value = "fleet.toml")]
    file: PathBuf,
    /// Write the layout here instead of to standard output.
    #[arg(long, short, value_name = "FILE.json")]
    out: Option<PathBuf>,
}

/// Writes the layout and says how to use it.
pub fn run(args: &LayoutArgs) -> anyhow::Result<ExitCode> {
    let fleet = crate::station_run::load_fleet(&args.file)?;
    let text = rpf_live::layout::layout_json(&fleet);
    match &args.out {
        None => outln!("{}", text.trim_end()),
        Some(path) => {
            std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?;
            errln!(
                "wrote {}: {} drones; in Foxglove, Layout → Import from file",
                path.display(),
                fleet.enabled().count()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use rpf_fleet::Fleet;
    use rpf_live::layout::layout_json;

    fn default_fleet() -> Fleet {
        Fleet::from_toml(crate::init::DEFAULT_FLEET, "fleet.toml").unwrap()
    }

    /// The shipped layout is the generator's, for the shipped fleet: regenerate it with
    /// `cargo run -- layout fleet.toml --out layouts/rpf-live.json`.
    #[test]
    fn the_shipped_layout_is_generated_from_the_shipped_fleet() {
        let shipped = include_str!("../layouts/rpf-live.json");
        assert!(
            shipped == layout_json(&default_fleet()),
            "run `cargo run -- layout fleet.toml --out layouts/rpf-live.json`"
        );
    }
}
