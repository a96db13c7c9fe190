//! The shipped policies' bytes (`models/rpf.onnx`, `models/ppo.onnx`), compiled into every
//! binary that links this crate, so that a fleet file or `rpf eval` works from any folder
//! without a copy of `models/` beside it, and the loading of a [`PolicySource`]. This module
//! is the one owner of those bytes: everything else names them by [`Shipped`] or
//! [`PolicySource`] (rpf-planner's plain values).

use std::path::Path;
use std::sync::Arc;

use rpf_planner::{FastPolicy, MethodName, PolicySource, Shipped};

use crate::error::PolicyError;
use crate::load::{LoadedPolicy, load_policy, load_policy_bytes};

/// The ONNX file of `shipped`, byte for byte as it was in `models/` when the binary was built.
pub const fn shipped_bytes(shipped: Shipped) -> &'static [u8] {
    match shipped {
        Shipped::Rpf => include_bytes!("../../models/rpf.onnx"),
        Shipped::Ppo => include_bytes!("../../models/ppo.onnx"),
    }
}

/// Loading a named policy, with every check of [`load_policy`].
pub trait Load {
    /// Reads (for a file) and loads it. Errors, and [`LoadedPolicy::path`], name the file,
    /// or a shipped policy as "the shipped policy rpf.onnx".
    fn load(&self) -> Result<LoadedPolicy, PolicyError>;
}

impl Load for Shipped {
    /// Loads the compiled-in bytes through the same checks as a file ([`load_policy_bytes`]:
    /// interface, weights, the tract cross-check), so a broken build cannot fly unchecked
    /// weights.
    fn load(&self) -> Result<LoadedPolicy, PolicyError> {
        load_policy_bytes(Path::new(&self.to_string()), shipped_bytes(*self))
    }
}

impl Load for PolicySource {
    fn load(&self) -> Result<LoadedPolicy, PolicyError> {
        match self {
            PolicySource::Shipped(s) => s.load(),
            PolicySource::File(path) => load_policy(path),
        }
    }
}

/// The policy `method` flies, loaded from `source` (`None` for a method that needs none,
/// `apf` and `orca`, which never read the file): what a caller that read a fleet file hands
/// the station's planner tick. The kind is checked where the method is built.
pub fn policy_for(method: MethodName, source: &PolicySource) -> Result<Option<Arc<FastPolicy>>, PolicyError> {
    if !method.needs_policy() {
        return Ok(None);
    }
    Ok(Some(Arc::new(source.load()?.fast)))
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    #[test]
    fn both_shipped_policies_load_checked_and_are_of_their_kind() {
        for s in Shipped::ALL {
            let loaded = s.load().unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(loaded.weights.kind, s.kind(), "{s}");
            assert!(loaded.weights.log_std.is_some(), "{s} records its exploration noise");
            assert_eq!(loaded.path, Path::new(&format!("the shipped policy {}", s.file_name())));
            assert_eq!(PolicySource::from(s).load().unwrap().weights, loaded.weights);
        }
    }

    #[test]
    fn a_file_source_reads_the_file_and_its_errors_name_it() {
        let missing = PolicySource::from(PathBuf::from("no/such/dir/p.onnx"));
        let e = missing.load().unwrap_err();
        assert!(
            matches!(e, PolicyError::Io { .. }) && e.to_string().starts_with("no/such/dir/p.onnx: "),
            "{e}"
        );
    }

    #[test]
    fn errors_of_shipped_bytes_name_the_shipped_policy() {
        // The error path of a shipped policy: the same loader, named as the shipped one.
        let name = Shipped::Ppo.to_string();
        let e = load_policy_bytes(Path::new(&name), &shipped_bytes(Shipped::Ppo)[..100]).unwrap_err();
        assert!(e.to_string().starts_with("the shipped policy ppo.onnx: "), "{e}");
    }

    #[test]
    fn only_the_methods_that_need_a_policy_read_it() {
        let missing = PolicySource::from(PathBuf::from("no/such/dir/p.onnx"));
        for method in [MethodName::Apf, MethodName::Orca] {
            assert!(policy_for(method, &missing).unwrap().is_none(), "{method:?}");
        }
        let e = policy_for(MethodName::Rpf, &missing).unwrap_err();
        assert!(e.to_string().starts_with("no/such/dir/p.onnx: "), "{e}");
        let ppo = policy_for(MethodName::Ppo, &Shipped::Ppo.into()).unwrap().unwrap();
        assert_eq!(ppo.kind(), rpf_planner::PolicyKind::Turn);
    }
}
