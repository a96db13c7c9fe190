//! The names of the policies a planner can fly: the shipped ones (`models/rpf.onnx`,
//! `models/ppo.onnx`) and files. Plain values: their bytes and their loading (with tract)
//! are rpf-policy's, so that a crate which only names a policy (the fleet file, the
//! station) links no ONNX runtime.

use std::path::{Path, PathBuf};

use super::PolicyKind;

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
    fn shipped_policies_are_named_by_their_file_and_kind() {
        for s in Shipped::ALL {
            assert_eq!(Shipped::of_kind(s.kind()), s);
            assert_eq!(s.to_string(), format!("the shipped policy {}", s.file_name()));
            assert_eq!(PolicySource::from(s).path(), None);
            assert_eq!(PolicySource::from(s).to_string(), s.to_string());
        }
        let file = PolicySource::from(PathBuf::from("no/such/dir/p.onnx"));
        assert_eq!(file.to_string(), "no/such/dir/p.onnx");
        assert_eq!(file.path(), Some(Path::new("no/such/dir/p.onnx")));
    }
}
