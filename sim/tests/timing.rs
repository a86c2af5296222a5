//! Prints the cost of one `advance(1 ms)` with the model's controller held (never asserted).

mod common;

use std::time::Instant;

/// CPU time of this thread, s (from the scheduler's own account, so that other processes on a
/// loaded machine do not count; `None` where /proc does not have it).
fn thread_cpu_time() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

use common::{cgw_slope, controller_force, five_link};
use footfall_model::Walker;
use footfall_sim::{Advance, World};

fn time_walk(name: &str, walker: footfall_model::AnyWalker, x: &[f64], u: &[f64], steps: u64) {
    let mut world = World::new(walker, x, u).unwrap();
    let k = world.walker().chain().dynamic_dof();
    let mut f = vec![0.0; k];
    // warm-up step outside the timed region
    let mut ticks = 0u64;
    let mut timed = std::time::Duration::ZERO;
    let mut force_time = std::time::Duration::ZERO;
    let mut cpu0 = None;
    let mut rhs0 = 0;
    while world.step_index() < steps {
        if world.step_index() > 0 && cpu0.is_none() {
            cpu0 = thread_cpu_time();
            rhs0 = world.rhs_evals();
        }
        let t0 = Instant::now();
        controller_force(&world, u, &mut f);
        let t1 = Instant::now();
        let out = world.advance(1e-3, &f);
        let t2 = Instant::now();
        if world.step_index() > 0 {
            ticks += 1;
            timed += t2 - t1;
            force_time += t1 - t0;
        }
        match out {
            Advance::Ran => {}
            Advance::Touchdown { .. } => world.apply_impact(u).unwrap(),
            other => panic!("{name}: {other:?}"),
        }
    }
    let cpu = cpu0
        .zip(thread_cpu_time())
        .map(|(a, b)| (b - a) / ticks as f64);
    let per = timed.as_secs_f64() / ticks as f64;
    if let Some(c) = cpu {
        println!(
            "{name}: thread CPU time per tick (advance + controller + timers) {:.2} µs",
            c * 1e6
        );
    }
    println!(
        "{name}: {:.2} right-hand sides per tick",
        (world.rhs_evals() - rhs0) as f64 / (ticks as f64)
    );
    println!(
        "{name}: advance(1 ms) {:.2} µs per tick ({ticks} ticks), controller {:.2} µs; {:.0}x real time for the physics",
        per * 1e6,
        force_time.as_secs_f64() / ticks as f64 * 1e6,
        1e-3 / per
    );
}

#[test]
fn print_the_cost_of_one_tick() {
    let (walker, gait) = cgw_slope();
    time_walk("cgw", walker, &gait.x, &gait.u, 6);
    let (walker, gait) = five_link();
    time_walk("five-link", walker, &gait.x, &gait.u, 6);
}

#[test]
fn print_the_cost_of_the_dynamics_alone() {
    for (name, (walker, gait)) in [("cgw", cgw_slope()), ("five-link", five_link())] {
        let world = World::new(walker, &gait.x, &gait.u).unwrap();
        let ch = world.walker().chain();
        let k = ch.dynamic_dof();
        let mut data = ch.create_data();
        let q = *world.state();
        let f = vec![0.1; k];
        let mut dd = vec![0.0; k];
        let n = 200_000;
        let t0 = Instant::now();
        let mut acc = 0.0;
        for i in 0..n {
            let mut phi = q.phi;
            phi[0] += i as f64 * 1e-9;
            ch.forward_dynamics(&mut data, &phi[..k], &q.dphi[..k], &f, &mut dd);
            acc += dd[0];
        }
        let per = t0.elapsed().as_secs_f64() / n as f64;
        let t1 = Instant::now();
        let mut g = 0.0;
        for i in 0..n {
            let mut s = q;
            s.phi[0] += i as f64 * 1e-9;
            g += world.walker().guard(&s, &gait.u);
            if world.walker().fall(0.0, &s).is_some() {
                g += 1.0;
            }
        }
        let per_g = t1.elapsed().as_secs_f64() / n as f64;
        println!(
            "{name}: forward dynamics {:.0} ns, guard + fall check {:.0} ns ({acc:.1} {g:.1})",
            per * 1e9,
            per_g * 1e9
        );
    }
}
