//! The counter counts: installed with the crate's own macro, as a test binary
//! of the workspace does.

use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use omnimpc_alloc_counter::{count_allocations, is_counting, thread_allocations};

omnimpc_alloc_counter::install!();

#[test]
fn the_installed_allocator_is_counting() {
    assert!(is_counting());
    let before = thread_allocations();
    drop(black_box(Box::new(black_box(7u64))));
    assert_eq!(thread_allocations().wrapping_sub(before), 1);
}

#[test]
fn a_vec_allocation_is_counted() {
    let (v, n) = count_allocations(|| black_box(vec![1u8; 100]));
    assert_eq!(v.len(), 100);
    assert_eq!(n, 1, "one buffer, one allocation");
}

#[test]
fn growing_a_vec_counts_its_reallocations() {
    // Capacity 1 growing to 1024 elements: one allocation, then a
    // reallocation at each doubling (2, 4, ..., 1024: 10 of them).
    let (v, n) = count_allocations(|| {
        let mut v: Vec<u64> = Vec::with_capacity(1);
        for k in 0..1024 {
            v.push(black_box(k));
        }
        v
    });
    assert_eq!(v.len(), 1024);
    assert!(n >= 2, "{n} allocations counted while growing a Vec");
}

#[test]
fn a_closure_that_does_not_allocate_counts_zero() {
    let mut buffer = vec![0.0f64; 64];
    let (sum, n) = count_allocations(|| {
        for (k, x) in buffer.iter_mut().enumerate() {
            *x = black_box(k as f64).sqrt();
        }
        buffer.iter().sum::<f64>()
    });
    assert!(sum > 0.0);
    assert_eq!(n, 0);
}

#[test]
fn another_threads_allocations_are_not_counted() {
    let go = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    // Spawned outside the window (spawning allocates on this thread).
    let worker = {
        let (go, done) = (Arc::clone(&go), Arc::clone(&done));
        std::thread::spawn(move || {
            while !go.load(Ordering::Acquire) {
                std::hint::spin_loop();
            }
            let ((), n) = count_allocations(|| {
                for _ in 0..100 {
                    drop(black_box(vec![0u8; 1000]));
                }
            });
            done.store(true, Ordering::Release);
            n
        })
    };
    // The worker allocates while this thread's window is open.
    let ((), here) = count_allocations(|| {
        go.store(true, Ordering::Release);
        while !done.load(Ordering::Acquire) {
            std::hint::spin_loop();
        }
    });
    let worker_count = worker.join().expect("worker");
    assert_eq!(worker_count, 100, "the worker counts its own allocations");
    assert_eq!(here, 0, "{here} of the worker's allocations counted here");
}

#[test]
fn counts_nest() {
    let ((inner, v), outer) = count_allocations(|| {
        let a = black_box(Box::new(1u32));
        let (v, inner) = count_allocations(|| black_box(vec![2u32; 8]));
        drop(a);
        (inner, v)
    });
    assert_eq!(v.len(), 8);
    assert_eq!(inner, 1);
    // The outer count holds the inner one, the box and the inner probe.
    assert!(outer > inner, "outer {outer}, inner {inner}");
}
