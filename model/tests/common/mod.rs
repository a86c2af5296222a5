//! Shared fixtures: the thesis' walkers at their starting gaits.
#![allow(dead_code)]

use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind};

pub const SLOPE_3DEG: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// (walker, gait) for each model: the CGW and NIP on 3°, the 5-link on flat ground.
pub fn gait(kind: ModelKind) -> (AnyWalker, Gait) {
    let slope = match kind {
        ModelKind::FiveLink => 0.0,
        _ => SLOPE_3DEG,
    };
    starting_gait(kind, slope, &Settings::default()).expect("starting gait")
}

/// Tight settings for reference computations.
pub fn tight() -> Settings {
    let s = Settings::default();
    Settings {
        tol: s.tol.with_rtol(1e-12),
        fd_step: 1e-5,
    }
}
