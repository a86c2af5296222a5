//! A control tick allocates nothing once the controller exists; its cost is printed (timings
//! are never asserted).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use footfall_controller::{Controller, ControllerConfig};
use footfall_model::ModelKind;

struct Counting;

thread_local! {
    /// Allocations made by this thread only: libtest's own threads allocate now and then while
    /// a test runs (seen as 4 stray allocations on a loaded machine), and they are not the code
    /// under test.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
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

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn tick_allocates_nothing() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (w, g) = common::gait(kind);
        let q = common::q_plus(&w, &g);
        let mut c = Controller::new(w, ControllerConfig::default(), &q, g.u.clone());
        let mut m = common::exact_measurement(&q, 0.0, [true, false]);
        let mut force = vec![0.0; q.n];
        let ticks = 2000;
        let before = allocs();
        let start = std::time::Instant::now();
        for i in 0..ticks {
            m.t = 0.001 * (i + 1) as f64;
            m.imu_rate += 1e-4;
            c.tick(&m, &mut force);
        }
        let elapsed = start.elapsed();
        let n = allocs() - before;
        assert_eq!(n, 0, "{kind:?}: {n} allocations in {ticks} ticks");
        assert!(force.iter().all(|f| f.is_finite()));
        eprintln!(
            "{kind:?}: {:.2} µs per tick",
            elapsed.as_secs_f64() * 1e6 / ticks as f64
        );
    }
}
