//! A counting global allocator for the allocation tests ("allocates nothing once warm") of the
//! crates that step P: a test binary installs it and compares [`thread_allocations`] before and
//! after the code under test.
//!
//! ```
//! use footfall_model::alloc_count::{thread_allocations, Counting};
//!
//! #[global_allocator]
//! static GLOBAL: Counting = Counting;
//!
//! fn main() {
//!     let before = thread_allocations();
//!     let v = vec![1u8; 16];
//!     assert_eq!(thread_allocations(), before + 1);
//!     drop(v);
//!     assert_eq!(thread_allocations(), before + 1, "freeing is not counted");
//! }
//! ```
//! It counts the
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
