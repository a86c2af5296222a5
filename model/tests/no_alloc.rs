//! Evaluating P, with or without Jacobians (analytic or finite differences), allocates nothing once its StepData exists.

mod common;

use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::ModelKind;

use footfall_model::alloc_count::{thread_allocations as allocs, Counting};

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
