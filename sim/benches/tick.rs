//! The cost of one simulator tick: `advance(1 ms)` with the model's own controller held over it,
//! through touchdowns, for the CGW and the 5-link, and the forward dynamics alone. These were
//! timing loops in `tests/timing.rs`; timings belong here, never asserted.
//! `cargo bench -p footfall-sim --bench tick`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind, Walker};
use footfall_sim::{Advance, World};

fn walkers() -> [(&'static str, AnyWalker, Gait); 2] {
    let (cgw, cgw_gait) = starting_gait(ModelKind::Cgw, 0.0524, &Settings::default()).unwrap();
    let (five, five_gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    [("cgw", cgw, cgw_gait), ("five-link", five, five_gait)]
}

/// One tick as the sim's control loop runs it: the controller's force at the true state, then
/// 1 ms of physics; a touchdown applies the impact, anything else starts the walk over.
fn tick(world: &mut World, start: &World, u: &[f64], force: &mut [f64]) {
    let q = world.state();
    let k = force.len();
    world.walker().control_force(
        world.time_since_impact(),
        &q.phi[..k],
        &q.dphi[..k],
        u,
        force,
    );
    match world.advance(1e-3, force) {
        Advance::Ran => {}
        Advance::Touchdown { .. } => world.apply_impact(u).unwrap(),
        _ => *world = start.clone(),
    }
}

fn ticks(c: &mut Criterion) {
    for (name, walker, gait) in walkers() {
        let start = World::new(walker, &gait.x, &gait.u).unwrap();
        let mut world = start.clone();
        let mut force = vec![0.0; world.walker().chain().dynamic_dof()];
        // warm-up outside the timed region: the first step's buffers and caches
        while world.step_index() < 1 {
            tick(&mut world, &start, &gait.u, &mut force);
        }
        c.bench_function(&format!("{name}/advance_1ms_with_controller"), |b| {
            b.iter(|| tick(black_box(&mut world), &start, &gait.u, &mut force))
        });
    }
}

fn dynamics(c: &mut Criterion) {
    for (name, walker, gait) in walkers() {
        let world = World::new(walker, &gait.x, &gait.u).unwrap();
        let ch = world.walker().chain();
        let k = ch.dynamic_dof();
        let mut data = ch.create_data();
        let q = *world.state();
        let f = vec![0.1; k];
        let mut dd = vec![0.0; k];
        c.bench_function(&format!("{name}/forward_dynamics"), |b| {
            b.iter(|| {
                ch.forward_dynamics(
                    &mut data,
                    black_box(&q.phi[..k]),
                    black_box(&q.dphi[..k]),
                    &f,
                    &mut dd,
                );
                dd[0]
            })
        });
        c.bench_function(&format!("{name}/guard_and_fall_check"), |b| {
            b.iter(|| {
                let s = black_box(q);
                world.walker().guard(&s, &gait.u)
                    + f64::from(world.walker().fall(0.0, &s).is_some())
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(3));
    targets = ticks, dynamics
}
criterion_main!(benches);
