//! A counting global allocator for the tests that prove a hot path allocates nothing.
//!
//! [`CountingAllocator`] forwards every call unchanged to [`std::alloc::System`] and counts,
//! per thread, the allocations (`alloc`, `alloc_zeroed`, `realloc`) and the deallocations
//! made on the calling thread. The count is per thread so that the test harness's other
//! threads (and other tests running at the same time) can neither mask nor fake a result;
//! code that runs on a thread of its own (an RT loop) reads that thread's count from inside
//! it.
//!
//! A test binary installs it once (each file in `tests/` is its own binary):
//!
//! ```
//! #[global_allocator]
//! static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
//!
//! fn main() {
//!     let mut buffer = [0.0f64; 4];
//!     let ((), n) = alloc_probe::count(|| buffer.iter_mut().for_each(|x| *x += 1.0));
//!     assert_eq!(n, 0);
//!
//!     // The counter is live: a real allocation is seen.
//!     let (v, n) = alloc_probe::count(|| Vec::<u8>::with_capacity(8));
//!     assert_eq!((v.capacity() >= 8, n), (true, 1));
//! }
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Const-initialised and without a destructor: touching them from inside the allocator
    // never allocates and never registers anything.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static DEALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn bump(counter: &'static std::thread::LocalKey<Cell<u64>>) {
    // `try_with`: while a thread shuts down its slot may be gone; those calls are not ours.
    let _ = counter.try_with(|n| n.set(n.get() + 1));
}

/// The system allocator, counting per thread. Install it with `#[global_allocator]`.
///
/// ```
/// #[global_allocator]
/// static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
///
/// fn main() {
///     let before = alloc_probe::allocations_on_this_thread();
///     let b = std::hint::black_box(Box::new(1u64));
///     assert_eq!(alloc_probe::allocations_on_this_thread() - before, 1);
///     drop(b);
/// }
/// ```
#[derive(Debug, Default)]
pub struct CountingAllocator;

impl CountingAllocator {
    /// The allocator (a unit value; the counts live in thread-locals).
    pub const fn new() -> Self {
        Self
    }
}

// SAFETY: forwards every call unchanged to the system allocator; the counting touches only
// const-initialised thread-local `Cell`s, which do not allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump(&ALLOCATIONS);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump(&ALLOCATIONS);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump(&ALLOCATIONS);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        bump(&DEALLOCATIONS);
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations and reallocations made on the calling thread so far (0 unless
/// [`CountingAllocator`] is the global allocator).
///
/// ```
/// #[global_allocator]
/// static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
///
/// fn main() {
///     let before = alloc_probe::allocations_on_this_thread();
///     let mut v = Vec::<u8>::with_capacity(1);
///     v.extend_from_slice(&[1, 2, 3, 4]); // grows: a reallocation
///     assert_eq!(alloc_probe::allocations_on_this_thread() - before, 2);
/// }
/// ```
pub fn allocations_on_this_thread() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Deallocations made on the calling thread so far (0 unless [`CountingAllocator`] is the
/// global allocator).
///
/// ```
/// #[global_allocator]
/// static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
///
/// fn main() {
///     let b = std::hint::black_box(Box::new(1u64));
///     let before = alloc_probe::deallocations_on_this_thread();
///     drop(b);
///     assert_eq!(alloc_probe::deallocations_on_this_thread() - before, 1);
/// }
/// ```
pub fn deallocations_on_this_thread() -> u64 {
    DEALLOCATIONS.with(Cell::get)
}

/// Panics unless the calling thread's allocations are counted: a test that proves zero
/// allocations calls it, so that its zero cannot come from a counter that is not
/// installed.
///
/// ```
/// #[global_allocator]
/// static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
///
/// fn main() {
///     alloc_probe::assert_counting();
/// }
/// ```
pub fn assert_counting() {
    let before = allocations_on_this_thread();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(
        allocations_on_this_thread() > before,
        "the counting allocator is not the global allocator"
    );
    drop(v);
}

/// Runs `f` and returns its result with the allocations and reallocations it made on the
/// calling thread.
///
/// ```
/// #[global_allocator]
/// static ALLOC: alloc_probe::CountingAllocator = alloc_probe::CountingAllocator::new();
///
/// fn main() {
///     let (sum, n) = alloc_probe::count(|| (1..=10u64).sum::<u64>());
///     assert_eq!((sum, n), (55, 0));
///     let (s, n) = alloc_probe::count(|| "heap".to_string());
///     assert_eq!((s.as_str(), n), ("heap", 1));
/// }
/// ```
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations_on_this_thread();
    let result = f();
    (result, allocations_on_this_thread() - before)
}

/// Runs `body` on a thread with a 64 MiB stack and waits for it, panicking if it did.
/// For the tests of the controller's cycle: its pipeline's delay line (16384 slots, about
/// 1 MB at 2 joints, 3 MB at 6) is built on the stack before it is boxed, and unoptimised
/// builds copy it more than once, more than a test thread's 2 MB.
pub fn on_big_stack(body: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(body)
        .expect("test thread")
        .join()
        .expect("no panic");
}
