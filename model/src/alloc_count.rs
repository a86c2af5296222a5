//! A counting global allocator for the allocation tests ("allocates nothing once warm") of the
//! crates that step P: a test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: footfall_model::alloc_count::Counting = footfall_model::alloc_count::Counting;
//! ```
//!
//! and compares [`thread_allocations`] before and after the code under test. It counts the
//! calling thread's allocations only: libtest's own threads allocate now and then while a test
//! runs (seen as 4 stray allocations on a loaded machine), and they are not the code under test.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting each thread's allocations.
pub struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

/// How many allocations this thread has made since it started (0 where [`Counting`] is not
/// the global allocator).
pub fn thread_allocations() -> usize {
    ALLOCS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
