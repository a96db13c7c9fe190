//! What the workspace's tests share, so that a rule of the test suite has one owner.
//!
//! - [`proptest_config`]: how many cases a fuzzing generator runs and from which seed
//!   (docs/fuzzing.md).
//! - [`mutate`] and [`natnet_gen`]: the fuzzing generators' byte mutations and NatNet
//!   datagrams, which the mocap client's and the recordings' generators both feed
//!   (mocap/tests/fuzz_session.rs, record/tests/fuzz_mcap.rs).
//! - [`alloc`]: the counting global allocator that proves a tick allocates nothing
//!   (planner/tests/alloc.rs, station/tests/alloc.rs).

// `deny`, not `forbid`, so that `alloc` alone can allow it: a global allocator is an
// `unsafe impl GlobalAlloc`. Nothing else here needs `unsafe`.
#![deny(unsafe_code)]

#[allow(unsafe_code)]
pub mod alloc;
pub mod mutate;
pub mod natnet_gen;

use proptest::test_runner::{Config, RngSeed};

/// The seed of every generator unless `PROPTEST_RNG_SEED` names another.
pub const SEED: u64 = 0x5eed_0016;

/// `default` cases (or `PROPTEST_CASES`), from [`SEED`] unless `PROPTEST_RNG_SEED` says
/// otherwise, so that a run of the suite is reproducible and CI does not fail by chance;
/// no failure files are written (a failing case is a regression test to add by hand).
pub fn proptest_config(default: u32) -> Config {
    let base = Config::default();
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default);
    let rng_seed = match base.rng_seed {
        RngSeed::Random => RngSeed::Fixed(SEED),
        fixed => fixed,
    };
    Config { cases, failure_persistence: None, rng_seed, ..base }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_count_and_a_fixed_seed_unless_the_environment_says_otherwise() {
        let c = proptest_config(17);
        if std::env::var_os("PROPTEST_CASES").is_none() {
            assert_eq!(c.cases, 17);
        }
        if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
            assert_eq!(c.rng_seed, RngSeed::Fixed(SEED));
        }
        assert!(c.failure_persistence.is_none());
    }
}
