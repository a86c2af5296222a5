//! Evaluating P, with or without Jacobians (analytic or finite differences), allocates nothing once its StepData exists.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::ModelKind;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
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
        let before = ALLOCS.load(Ordering::SeqCst);
        let mut d = StepData::new(&w);
        assert!(
            ALLOCS.load(Ordering::SeqCst) > before,
            "the counter sees allocations"
        );
        for jac in [
            None,
            Some(JacobianMethod::Analytic),
            Some(JacobianMethod::Forward),
            Some(JacobianMethod::Central),
        ] {
            step(&w, &mut d, &gait.x, &gait.u, jac, &s).unwrap();
            let before = ALLOCS.load(Ordering::SeqCst);
            for _ in 0..5 {
                step(&w, &mut d, &gait.x, &gait.u, jac, &s).unwrap();
            }
            let n = ALLOCS.load(Ordering::SeqCst) - before;
            assert_eq!(n, 0, "{kind:?} {jac:?}: {n} allocations in 5 steps");
        }
    }
}
