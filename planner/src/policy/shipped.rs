//! The shipped policies (`models/rpf.onnx`, `models/ppo.onnx`), compiled into every binary
//! that links this crate, so that a fleet file or `rpf eval` works from any folder without a
//! copy of `models/` beside it. This module is their one owner: everything else names them
//! by [`Shipped`] or [`PolicySource`].

use std::path::{Path, PathBuf};

use super::{LoadedPolicy, PolicyKind, load_policy, load_policy_bytes};
use crate::error::PolicyError;

/// One of the policies built into the binary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shipped {
    /// `models/rpf.onnx`: the gains (η, λ) of RPF, the product's and the paper's.
    Rpf,
    /// `models/ppo.onnx`: the heading change of the vanilla PPO baseline.
    Ppo,
}

impl Shipped {
    /// Both, in a fixed order.
    pub const ALL: [Shipped; 2] = [Shipped::Rpf, Shipped::Ppo];

    /// The shipped policy of `kind`: what a method that needs that kind flies by default.
    pub const fn of_kind(kind: PolicyKind) -> Self {
        match kind {
            PolicyKind::Gains => Shipped::Rpf,
            PolicyKind::Turn => Shipped::Ppo,
        }
    }

    /// The kind the file holds (checked again at load: the bytes are the authority).
    pub const fn kind(self) -> PolicyKind {
        match self {
            Shipped::Rpf => PolicyKind::Gains,
            Shipped::Ppo => PolicyKind::Turn,
        }
    }

    /// Its file name in the repository's `models/`, for messages.
    pub const fn file_name(self) -> &'static str {
        match self {
            Shipped::Rpf => "rpf.onnx",
            Shipped::Ppo => "ppo.onnx",
        }
    }

    /// The ONNX file, byte for byte as it was in `models/` when the binary was built.
    pub const fn bytes(self) -> &'static [u8] {
        match self {
            Shipped::Rpf => include_bytes!("../../../models/rpf.onnx"),
            Shipped::Ppo => include_bytes!("../../../models/ppo.onnx"),
        }
    }

    /// Loads it through the same checks as a file ([`load_policy_bytes`]: interface,
    /// weights, the tract cross-check), so a broken build cannot fly unchecked weights.
    /// Errors, and [`LoadedPolicy::path`], name it as "the shipped policy rpf.onnx".
    pub fn load(self) -> Result<LoadedPolicy, PolicyError> {
        load_policy_bytes(Path::new(&self.to_string()), self.bytes())
    }
}

impl std::fmt::Display for Shipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the shipped policy {}", self.file_name())
    }
}

/// Which policy a planner flies: a built-in one, or an ONNX file the user named. A typed
/// value rather than a path, so that "no policy given" can never be mistaken for a file
/// that happens to be missing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum PolicySource {
    /// Built into the binary.
    Shipped(Shipped),
    /// An ONNX file (docs/policy-onnx.md).
    File(PathBuf),
}

impl PolicySource {
    /// Reads (for a file) and loads it, with every check of [`load_policy`].
    pub fn load(&self) -> Result<LoadedPolicy, PolicyError> {
        match self {
            PolicySource::Shipped(s) => s.load(),
            PolicySource::File(path) => load_policy(path),
        }
    }

    /// The file, if it is one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PolicySource::Shipped(_) => None,
            PolicySource::File(path) => Some(path),
        }
    }
}

impl From<Shipped> for PolicySource {
    fn from(s: Shipped) -> Self {
        PolicySource::Shipped(s)
    }
}

impl From<PathBuf> for PolicySource {
    fn from(path: PathBuf) -> Self {
        PolicySource::File(path)
    }
}

impl std::fmt::Display for PolicySource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PolicySource::Shipped(s) => s.fmt(f),
            PolicySource::File(path) => path.display().fmt(f),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_shipped_policies_load_checked_and_are_of_their_kind() {
        for s in Shipped::ALL {
            let loaded = s.load().unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(loaded.weights.kind, s.kind(), "{s}");
            assert_eq!(Shipped::of_kind(s.kind()), s);
            assert!(loaded.weights.log_std.is_some(), "{s} records its exploration noise");
            assert_eq!(loaded.path, Path::new(&format!("the shipped policy {}", s.file_name())));
            assert_eq!(PolicySource::from(s).path(), None);
        }
    }

    #[test]
    fn a_file_source_reads_the_file_and_its_errors_name_it() {
        let missing = PolicySource::from(PathBuf::from("no/such/dir/p.onnx"));
        assert_eq!(missing.to_string(), "no/such/dir/p.onnx");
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
        let e = load_policy_bytes(Path::new(&name), &Shipped::Ppo.bytes()[..100]).unwrap_err();
        assert!(e.to_string().starts_with("the shipped policy ppo.onnx: "), "{e}");
    }
}
