//! A fleet file stored in a recording (`rpf replay` without `--fleet`): written to a
//! temporary copy to be checked, it names its policy relative to where the original was.

use std::path::Path;

use rpf_planner::{PolicySource, Shipped};

/// A stored fleet that names a policy file names it relative to the original fleet file, but
/// was resolved against the temporary copy at `copy`: move it back under `base`, the
/// original's folder. A fleet that names none flies the shipped policy, as it did when
/// recorded. Recordings made before the policies were built in name `models/rpf.onnx` (the
/// default fleet's key): when that file is not there, the shipped policy of the same name
/// replays them, and the returned note says so.
pub fn rebase_policy(policy: &mut PolicySource, copy: &Path, base: &Path) -> Option<String> {
    let PolicySource::File(path) = policy else { return None };
    let rel = path.strip_prefix(copy.parent().unwrap_or(Path::new(""))).ok()?.to_path_buf();
    let rebased = base.join(&rel);
    let shipped = Shipped::ALL.into_iter().find(|s| rel == Path::new("models").join(s.file_name()));
    match shipped {
        Some(s) if !rebased.is_file() => {
            *policy = PolicySource::Shipped(s);
            Some(format!(
                "the recording's fleet names {}, which is not here; replaying with {s}",
                rebased.display()
            ))
        }
        _ => {
            *path = rebased;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_fleet_keeps_the_shipped_policy_and_rebases_a_named_file() {
        let copy = Path::new("/tmp/xyz/fleet.toml");
        let lab = tempfile::tempdir().unwrap();
        let base = lab.path();
        let mut shipped = PolicySource::Shipped(Shipped::Rpf);
        assert_eq!(rebase_policy(&mut shipped, copy, base), None);
        assert_eq!(shipped, PolicySource::Shipped(Shipped::Rpf));
        // A file the fleet named, next to the original fleet file.
        std::fs::create_dir_all(base.join("models")).unwrap();
        std::fs::write(base.join("models/rpf.onnx"), b"").unwrap();
        let mut named = PolicySource::File("/tmp/xyz/models/rpf.onnx".into());
        assert_eq!(rebase_policy(&mut named, copy, base), None);
        assert_eq!(named, PolicySource::File(base.join("models/rpf.onnx")));
        let mut own = PolicySource::File("/tmp/xyz/mine.onnx".into());
        assert_eq!(rebase_policy(&mut own, copy, base), None);
        assert_eq!(own, PolicySource::File(base.join("mine.onnx")));
        // An older recording replayed away from the repository: the old default, built in now.
        let mut old = PolicySource::File("/tmp/xyz/models/ppo.onnx".into());
        let note = rebase_policy(&mut old, copy, base).unwrap();
        assert_eq!(old, PolicySource::Shipped(Shipped::Ppo));
        assert!(note.contains("models/ppo.onnx") && note.contains("the shipped policy ppo.onnx"), "{note}");
        // An absolute path elsewhere stays.
        let mut absolute = PolicySource::File("/opt/policies/p.onnx".into());
        assert_eq!(rebase_policy(&mut absolute, copy, base), None);
        assert_eq!(absolute, PolicySource::File("/opt/policies/p.onnx".into()));
    }
}
