//! A counting global allocator, for the tests that prove a tick allocates nothing
//! (planner/tests/alloc.rs, station/tests/alloc.rs).
//!
//! [`Counting`] wraps the system allocator and counts, per thread, every allocation and
//! reallocation. Counting per thread keeps a measurement exact while the test harness runs
//! other tests (which allocate freely) on other threads. A test binary installs it with
//!
//! ```text
//! #[global_allocator]
//! static GLOBAL: rpf_testkit::alloc::Counting = rpf_testkit::alloc::Counting;
//! ```
//!
//! and measures with [`allocations_in`], which refuses to measure (panics) when the
//! counter is not the global allocator, so a test cannot pass by counting nothing.
//!
//! This is the crate's one module with `unsafe`: [`GlobalAlloc`] is an `unsafe` trait, and
//! a global allocator is the only way to see every allocation a tick makes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

/// The system allocator, counting this thread's allocations and reallocations.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counting;

thread_local! {
    // `const` and without a destructor: reading it never allocates or registers anything.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_one() {
    // `try_with` fails only while the thread is being torn down; nothing is measured then.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards to `System` with the caller's arguments unchanged, so the
// `GlobalAlloc` contract holds exactly as it does for `System`; counting touches only a
// thread-local `Cell`.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller upholds `alloc`'s contract, which `System.alloc` shares.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: `ptr` came from this allocator, i.e. from `System`, with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, i.e. from `System`, with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations this thread has made so far (0 forever unless [`Counting`] is the global
/// allocator).
fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Whether [`Counting`] is this binary's global allocator: a box it did not count means
/// it is not.
pub fn is_installed() -> bool {
    let before = allocations();
    drop(black_box(Box::new(0u64)));
    allocations() > before
}

/// Allocations made by this thread while running `f`, and its result.
///
/// # Panics
///
/// If [`Counting`] is not the global allocator: every count would be 0, and a test of
/// "allocates nothing" would pass whatever the code does.
pub fn allocations_in<R>(f: impl FnOnce() -> R) -> (usize, R) {
    assert!(
        is_installed(),
        "rpf_testkit::alloc::Counting is not the global allocator: add \
         `#[global_allocator] static GLOBAL: rpf_testkit::alloc::Counting = rpf_testkit::alloc::Counting;`"
    );
    let before = allocations();
    let r = black_box(f());
    let after = allocations();
    (after - before, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The testkit's own test binary keeps the system allocator, so the guard must see
    /// that nothing is counted.
    #[test]
    fn without_the_global_allocator_nothing_is_counted_and_measuring_refuses() {
        assert!(!is_installed());
        let refused = std::panic::catch_unwind(|| allocations_in(|| vec![1u8; 8]));
        assert!(refused.is_err());
    }
}
