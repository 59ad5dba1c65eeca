#![doc = include_str!("../README.md")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Allocations and reallocations made by this thread since it started.
    /// Const-initialised, so reading or bumping it never allocates.
    static THREAD_ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Count one allocation for the calling thread. During the thread-local's
/// destruction (a thread exiting) the call is silently not counted.
fn count_one() {
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get().wrapping_add(1)));
}

/// A global allocator that forwards to [`System`] and counts each thread's
/// allocations and reallocations (see the crate documentation).
#[derive(Clone, Copy, Debug, Default)]
pub struct CountingAllocator;

// SAFETY: every method forwards its arguments unchanged to the system
// allocator, which upholds `GlobalAlloc`'s contract; the only addition is a
// bump of a const-initialised thread-local counter, which does not allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller's contract is forwarded unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller's contract is forwarded unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: `ptr` came from this allocator, i.e. from `System`; the
        // caller's contract is forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, i.e. from `System`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Install [`CountingAllocator`] as the `#[global_allocator]` of the crate it
/// is invoked in (a test binary; invoke it once, at the crate root).
#[macro_export]
macro_rules! install {
    () => {
        #[global_allocator]
        static OMNIMPC_COUNTING_ALLOCATOR: $crate::CountingAllocator = $crate::CountingAllocator;
    };
}

/// The number of allocations and reallocations the calling thread has made so
/// far (wrapping). Differences of two readings count what happened in
/// between; 0 forever if [`CountingAllocator`] is not the global allocator
/// (see [`is_counting`]).
pub fn thread_allocations() -> usize {
    THREAD_ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

/// Whether allocations on this thread are being counted, i.e. whether
/// [`CountingAllocator`] is the global allocator: a probe allocation is made
/// and must be seen.
pub fn is_counting() -> bool {
    let before = thread_allocations();
    drop(std::hint::black_box(Box::new(std::hint::black_box(0u64))));
    thread_allocations() != before
}

/// Run `f` and return its result with the number of allocations and
/// reallocations the calling thread made while it ran (those of other threads
/// are not counted). Calls nest: an inner count is part of the outer one.
///
/// # Panics
///
/// If [`CountingAllocator`] is not the global allocator ([`is_counting`] is
/// false): the count would be 0 whatever `f` does, and an "allocates nothing"
/// test must not pass vacuously.
pub fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    assert!(
        is_counting(),
        "omnimpc_alloc_counter::count_allocations: CountingAllocator is not the global allocator \
         (add `omnimpc_alloc_counter::install!();` to the test binary)"
    );
    let before = thread_allocations();
    let result = f();
    let count = thread_allocations().wrapping_sub(before);
    (result, count)
}
