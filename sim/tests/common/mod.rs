//! Shared fixtures of the sim tests.
#![allow(dead_code)]

use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind, Walker};
use footfall_sim::{Advance, World};

/// The passive CGW gait on a 3° slope.
pub fn cgw_slope() -> (AnyWalker, Gait) {
    starting_gait(ModelKind::Cgw, 0.0524, &Settings::default()).expect("CGW gait")
}

/// The 5-link's controlled gait on flat ground.
pub fn five_link() -> (AnyWalker, Gait) {
    starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).expect("5-link gait")
}

/// The model's own continuous controller at the world's true state, as the held force.
pub fn controller_force(world: &World, u: &[f64], out: &mut [f64]) {
    let q = world.state();
    let k = out.len();
    world
        .walker()
        .control_force(world.time_since_impact(), &q.phi[..k], &q.dphi[..k], u, out);
}

/// Run ticks of `dt` with the controller held over each until something other than `Ran`.
pub fn run_until_event(world: &mut World, u: &[f64], dt: f64, max_ticks: usize) -> Advance {
    let k = world.walker().chain().dynamic_dof();
    let mut force = vec![0.0; k];
    for _ in 0..max_ticks {
        controller_force(world, u, &mut force);
        match world.advance(dt, &force) {
            Advance::Ran => {}
            other => return other,
        }
    }
    Advance::Ran
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
