//! The counting allocator installed, as the allocation tests install it: it counts this
//! thread's allocations and reallocations, and frees are not allocations.

use std::sync::atomic::{AtomicBool, Ordering};

use rpf_testkit::alloc::{Counting, allocations_in, is_installed};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn it_counts_allocations_and_reallocations_on_this_thread() {
    assert!(is_installed());
    let (n, v) = allocations_in(|| vec![1u8; 100]);
    assert_eq!((n, v.len()), (1, 100));
    let mut v = v;
    let (n, ()) = allocations_in(|| v.reserve_exact(1000));
    assert_eq!(n, 1, "one reallocation");
    let (n, ()) = allocations_in(|| drop(v));
    assert_eq!(n, 0, "a free is not an allocation");
    let (n, x) = allocations_in(|| 2 + 2);
    assert_eq!((n, x), (0, 4));
}

/// The other thread allocates while this one's window is open (the flags order it), and
/// this one still counts nothing.
#[test]
fn another_threads_allocations_are_not_counted() {
    let started = AtomicBool::new(false);
    let go = AtomicBool::new(false);
    let n = std::thread::scope(|s| {
        let measuring = s.spawn(|| {
            allocations_in(|| {
                started.store(true, Ordering::SeqCst);
                while !go.load(Ordering::SeqCst) {
                    std::hint::spin_loop();
                }
            })
            .0
        });
        while !started.load(Ordering::SeqCst) {
            std::hint::spin_loop();
        }
        let garbage: Vec<Vec<u8>> = (0..100).map(|k| vec![0; k + 1]).collect();
        go.store(true, Ordering::SeqCst);
        drop(garbage);
        measuring.join()
    });
    assert_eq!(n.ok(), Some(0));
}
