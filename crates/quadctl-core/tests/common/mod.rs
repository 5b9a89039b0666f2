//! The counting allocator the allocation tests share (each test binary installs it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts allocations per thread: the test harness allocates on its own threads (output
/// capture, other tests running in parallel), which a process-wide counter saw and which made
/// this test fail intermittently. Only the measuring thread's count is read.
struct Counting;

thread_local! {
    // `const` initialisation: reading it never allocates (no lazy initialisation).
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

pub fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // `try_with`: during thread teardown the slot may be gone; such allocations are not ours.
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;
