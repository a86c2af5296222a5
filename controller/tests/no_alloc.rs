//! A control tick allocates nothing once the controller exists; its cost is printed (timings
//! are never asserted).

mod common;

use footfall_controller::{Controller, ControllerConfig};
use footfall_model::ModelKind;

use footfall_model::alloc_count::{thread_allocations as allocs, Counting};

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
