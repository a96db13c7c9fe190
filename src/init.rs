//! `rpf init [DIR]`: writes the repository's commented six-drone fleet file as
//! `DIR/fleet.toml`, so that an installed `rpf` can start a lab's fleet from any folder. It
//! names no policy file: the shipped policy built into the binary flies it.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;

use crate::UsageError;

/// The repository's `fleet.toml`, as of this build.
pub const DEFAULT_FLEET: &str = include_str!("../fleet.toml");

/// Arguments of `rpf init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// The folder to write fleet.toml into; created if it does not exist.
    #[arg(default_value = ".")]
    pub dir: PathBuf,
    /// Overwrite an existing fleet.toml.
    #[arg(long)]
    pub force: bool,
}

/// Writes the fleet file and says what to run next.
pub fn run(args: &InitArgs) -> anyhow::Result<ExitCode> {
    let path = write(&args.dir, args.force)?;
    let shown = path.display();
    println!("wrote {shown}: six Crazyflies on two Crazyradios, every key commented");
    println!("next: `rpf check {shown}` validates it, `rpf sim {shown}` flies it in simulation");
    Ok(ExitCode::SUCCESS)
}

/// Writes [`DEFAULT_FLEET`] into `dir` and returns the file's path. Without `force` an
/// existing file is never touched: the check and the creation are one `create_new`, so a
/// file appearing in between is refused too.
fn write(dir: &Path, force: bool) -> anyhow::Result<PathBuf> {
    let path = if dir == Path::new(".") { PathBuf::from("fleet.toml") } else { dir.join("fleet.toml") };
    if dir.exists() && !dir.is_dir() {
        return Err(UsageError(format!("{}: not a folder", dir.display())).into());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut options = std::fs::OpenOptions::new();
    options.write(true);
    if force {
        options.create(true).truncate(true);
    } else {
        options.create_new(true);
    }
    let mut file = match options.open(&path) {
        Ok(file) => file,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(UsageError(format!(
                "{} already exists; `rpf init --force` overwrites it",
                path.display()
            ))
            .into());
        }
        Err(e) => return Err(e).with_context(|| format!("creating {}", path.display())),
    };
    file.write_all(DEFAULT_FLEET.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_fleet_checks_clean_and_flies_the_shipped_policy() {
        let c = rpf_fleet::check_str(DEFAULT_FLEET, "fleet.toml");
        // The default fleet swaps places: each goal is another drone's pad, which `rpf
        // check` warns of (a refused drone blocks it); nothing else is reported.
        let others: Vec<_> =
            c.diagnostics.items.iter().filter(|d| !d.message.contains("its pad blocks the goal")).collect();
        assert!(others.is_empty(), "{}", c.diagnostics);
        assert_eq!(c.diagnostics.items.len(), 6, "{}", c.diagnostics);
        let fleet = c.fleet.unwrap();
        assert_eq!(fleet.planner.policy, rpf_planner::PolicySource::Shipped(rpf_planner::Shipped::Rpf));
    }

    #[test]
    fn init_creates_the_folder_and_refuses_to_overwrite_without_force() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("lab/fleet");
        let path = write(&dir, false).unwrap();
        assert_eq!(path, dir.join("fleet.toml"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), DEFAULT_FLEET);
        std::fs::write(&path, "# mine\n").unwrap();
        let e = write(&dir, false).unwrap_err();
        assert!(e.downcast_ref::<UsageError>().is_some(), "{e}");
        assert!(e.to_string().contains("fleet.toml already exists; `rpf init --force`"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "# mine\n", "left untouched");
        write(&dir, true).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), DEFAULT_FLEET);
        let e = write(&path, false).unwrap_err();
        assert!(e.to_string().ends_with("fleet.toml: not a folder"), "{e}");
    }
}
