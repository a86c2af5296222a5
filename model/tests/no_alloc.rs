//! Evaluating P, with or without Jacobians (analytic or finite differences), allocates nothing once its StepData exists.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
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
fn poincare_map_allocates_nothing_once_warmed_up() {
    for kind in [ModelKind::Cgw, ModelKind::Nip, ModelKind::FiveLink] {
        let (w, gait) = common::gait(kind);
        let s = Settings::default();
        let before = allocs();
        let mut d = StepData::new(&w);
        assert!(allocs() > before, "the counter sees allocations");
        for jac in [
            None,
            Some(JacobianMethod::Analytic),
            Some(JacobianMethod::Forward),
            Some(JacobianMethod::Central),
        ] {
            step(&w, &mut d, &gait.x, &gait.u, jac, &s).unwrap();
            let before = allocs();
            for _ in 0..5 {
                step(&w, &mut d, &gait.x, &gait.u, jac, &s).unwrap();
            }
            let n = allocs() - before;
            assert_eq!(n, 0, "{kind:?} {jac:?}: {n} allocations in 5 steps");
        }
    }
}
