//! The 5-link's capture boundary with the swing-leg length at touchdown as an input (thesis
//! 6.1.2, Fig 6.5; [`crate::energy_five_link`]): the rigid walker at pre-impact kinetic energy E
//! touching down with its swing leg at l_swing of its length, simulated under the 5-link
//! controller, sampled over E and l_swing and fitted with l_swing as the second input.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind, Walker};
use serde::Serialize;

use super::cgw::CGW_ENERGY_DEFINITION;
use super::{
    check_order_and_grid, energy_at, model_at, sample_grid, CurvesError, FitReport, GridMap,
    OnProgress, Progress,
};
use crate::energy::Curve;
use crate::energy_five_link::{five_link_curve_of_capture, gait_kinetic_energy, FiveLinkCapture};

/// Default regression order of the 5-link boundary.
pub const FIVE_LINK_DEFAULT_ORDER: usize = 3;
/// Default grid points per input (every point is a scan and bisection of whole 5-link steps,
/// about 0.2 s each).
pub const FIVE_LINK_DEFAULT_GRID: usize = 7;
/// The sampled energies are these multiples of the starting gait's pre-impact kinetic energy.
pub const FIVE_LINK_ENERGY_FACTORS: (f64, f64) = (0.5, 2.0);
/// The sampled swing-leg lengths at touchdown, fractions of the full leg (the planner's bounds on
/// l_swing).
pub const FIVE_LINK_L_SWING: (f64, f64) = (0.85, 0.99);

/// Everything `footfall curves --model five-link` reports. The top-level fit is the boundary;
/// its second input is the swing-leg length fraction (`mu[1]`, `sigma[1]`), not Δz.
#[derive(Debug, Clone, Serialize)]
pub struct FiveLinkCurvesReport {
    pub model: &'static str,
    pub energy_definition: &'static str,
    /// What the regression's second input is.
    pub second_input: &'static str,
    /// Full leg length, m, and total mass, kg (Table 7.2).
    pub leg_m: f64,
    pub mass_kg: f64,
    /// Controls [Kp3, Kp4, Kd3, Kd4, l_step, l_swing] of the swing after the impact.
    pub controls: [f64; 6],
    /// Pre-impact kinetic energy of the starting gait, J.
    pub gait_kinetic_energy_j: f64,
    pub grid: usize,
    #[serde(flatten)]
    pub capture: FitReport,
    /// The sampled leg lengths (fractions).
    pub domain_l_swing: [f64; 2],
    /// Δx_cp at the gait's energy with the swing leg at the shortest and the longest sampled
    /// length, m (Fig 6.5 (a) vs (b)).
    pub bent_vs_straight_m: [f64; 2],
    pub finding: String,
    /// The samples (E, l_swing, Δx), for the plot.
    pub samples: Vec<[f64; 3]>,
    pub elapsed_s: f64,
}

/// Progress units of [`five_link_curves`] on a `grid`: one per grid point (advanced by the
/// caller's [`GridMap`]), two for Fig 6.5.
pub fn five_link_total_ticks(grid: usize) -> u64 {
    (grid * grid + 2) as u64
}

/// Sample the 5-link's capture boundary over E_[n-1] (0.5 to 2 times the starting gait's
/// pre-impact kinetic energy) and l_swing (0.85 .. 0.99) through `map`, fit it at `order` and
/// compare a bent with a straight swing leg at the gait's energy (Fig 6.5).
pub fn five_link_curves(
    order: usize,
    grid: usize,
    map: GridMap,
    progress: OnProgress,
) -> Result<FiveLinkCurvesReport, CurvesError> {
    check_order_and_grid(order, grid)?;
    progress(Progress::Stage("the 5-link's starting gait"));
    let (walker, gait) = model_at(
        starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()),
        || "finding the 5-link's starting gait".into(),
    )?;
    let AnyWalker::FiveLink(fl) = walker else {
        return Err(CurvesError::Request(
            "the starting gait is not the 5-link's".into(),
        ));
    };
    let e_gait = energy_at(gait_kinetic_energy(&fl, &gait.x), || {
        "the kinetic energy of the 5-link's starting gait".into()
    })?;
    let c = energy_at(FiveLinkCapture::thesis(), || "building the 5-link".into())?;
    let e_range = (
        FIVE_LINK_ENERGY_FACTORS.0 * e_gait,
        FIVE_LINK_ENERGY_FACTORS.1 * e_gait,
    );
    let l_range = FIVE_LINK_L_SWING;
    progress(Progress::Stage("sampling the 5-link capture boundary"));
    let point = |e: f64, l: f64| five_link_curve_of_capture(&c, e, l).ok();
    let samples = sample_grid(e_range, l_range, grid, map, &point);
    let capture = FitReport::fit(
        Curve::Capture,
        "Fig 6.5",
        &samples,
        order,
        (e_range, l_range),
        || {
            format!(
            "fitting the 5-link capture boundary (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
        },
    )?;
    progress(Progress::Stage(
        "Fig 6.5: bent and straight swing leg at the gait's energy",
    ));
    let at = |l: f64| {
        let r = energy_at(five_link_curve_of_capture(&c, e_gait, l), || {
            format!("the 5-link boundary at E = {e_gait:.3} J, l_swing = {l}")
        });
        progress(Progress::Advance(1));
        r
    };
    let bent = at(l_range.0)?;
    let straight = at(l_range.1)?;
    let finding = format!(
        "At the gait's pre-impact kinetic energy ({e_gait:.3} J) the longest step that still vaults over the new \
         foot is {bent:.4} m with the swing leg at {:.2} of its length at touchdown and {straight:.4} m at {:.2}: \
         bending the swing leg {} the capture point {:.1} mm {} (Fig 6.5 (b) says forward).",
        l_range.0,
        l_range.1,
        if bent > straight { "moves" } else { "does not move" },
        (bent - straight).abs() * 1000.0,
        if bent > straight { "forward" } else { "back" }
    );
    Ok(FiveLinkCurvesReport {
        model: "five-link",
        energy_definition: CGW_ENERGY_DEFINITION,
        second_input: "swing-leg length at touchdown, fraction of the full leg",
        leg_m: fl.leg_length(),
        mass_kg: fl.chain().total_mass(),
        controls: c.u,
        gait_kinetic_energy_j: e_gait,
        grid,
        capture,
        domain_l_swing: [l_range.0, l_range.1],
        bent_vs_straight_m: [bent, straight],
        finding,
        samples,
        elapsed_s: 0.0,
    })
}
