//! Gap crossing by energy management with the NIP (thesis 5.1, 5.2, 7.2, Fig 7.4).
//!
//! The walker goes steadily downhill at its nominal energy. Ahead lies a gap it cannot cross at
//! that energy: from the last foothold before the near lip, the far lip lies beyond the curve of
//! capture. So it steps short, left of the curve of equal energy, gaining energy every step; once
//! the gap's curve of capture clears the far lip (with a margin), it crosses, losing the energy
//! of the long step; then it steps long, right of the curve of equal energy, to shed the surplus
//! until it is back at its nominal energy.
//!
//! The footholds are chosen from the exact curves ([`crate::energy`]) and every step is then
//! taken on the real model (the Poincaré map of the NIP on the terrain with the gap), so a fall
//! is a fall of the simulated walker, not of the decision rule.
//!
//! [`walk_gap`] is Fig 7.4 whole, as `footfall gap` runs it: it checks the gap and the energy,
//! builds the terrain and the thesis NIP, walks and reports ([`GapReport`]). The thesis gives
//! neither the slope nor the gap of Fig 7.4; [`walk_thesis_gap`] (`footfall gap --thesis`) walks
//! the terrain its numbers imply ([`THESIS_SLOPE`], [`THESIS_GAP`]), the default (3°, [`DEFAULT_GAP`])
//! stays beside it.

use footfall_model::figure::{section_figure, StickFigure};
use footfall_model::models::InvertedPendulum;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::terrain::{Ground, TerrainError};
use footfall_model::text::{describe_slope, fmt_num};
use footfall_model::{AnyWalker, FullState, ModelError, Terrain, Walker};

use crate::energy::{curve_of_capture, curve_of_equal_energy, post_impact_energy, EnergyError};

/// The decision rule's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GapSettings {
    /// Pre-impact local energy of the steady gait, J.
    pub nominal_energy: f64,
    /// Accumulating steps are this fraction of the equal-energy step.
    pub short_fraction: f64,
    /// Land at least this far beyond the far lip and before the near lip, m.
    pub lip_margin: f64,
    /// The crossing step must be this much shorter than the curve of capture, m.
    pub capture_margin: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
}

impl Default for GapSettings {
    fn default() -> Self {
        GapSettings {
            nominal_energy: 10.5,
            short_fraction: 0.5,
            lip_margin: 0.03,
            capture_margin: 0.02,
            max_steps: 40,
        }
    }
}

/// One touchdown of the walk.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GapStep {
    pub step: usize,
    /// The phase the step was taken in: nominal, accumulate, cross, shed.
    pub phase: Phase,
    /// Pre-impact local energy of this touchdown, J.
    pub energy_j: f64,
    /// Where the foot touched down, m.
    pub foothold_x: f64,
    /// The step that led here, m.
    pub step_m: f64,
    /// The curve of capture from this foothold at its post-impact energy (the longest safe next
    /// step), m; null where the walk did not compute it (the last touchdown).
    pub capture_dx: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Nominal,
    Accumulate,
    Cross,
    Shed,
}

/// The walk over the gap. The JSON keys are the field names.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GapCrossing {
    pub steps: Vec<GapStep>,
    pub crossed: bool,
    pub fell: bool,
    /// Why it fell or stopped, if it did.
    pub reason: Option<String>,
    /// The step that lands beyond the gap.
    pub crossing_step: Option<usize>,
    /// Post-impact local energy of the crossing touchdown, J.
    pub energy_after_j: Option<f64>,
    /// Pre-impact minus post-impact energy of the crossing, J.
    pub energy_lost_j: Option<f64>,
    /// The gap [x0, x1].
    pub gap: [f64; 2],
}

fn local_energy(w: &InvertedPendulum, x: &[f64]) -> Result<f64, ModelError> {
    let mut q = FullState::<f64>::zeros(2);
    w.unproject(x, &mut q)?;
    Ok(w.local_energy(&q))
}

/// The step from the stance foot `xs` to `xs + dx` rises by Δz on this terrain.
fn rise(t: &Terrain, xs: f64, dx: f64) -> f64 {
    t.height(xs + dx) - t.height(xs)
}

/// The steady step that gives the nominal pre-impact energy on this terrain (bisection on the
/// equal-energy relation of the map: E⁺(E_nom, Δx) = E_nom).
pub fn nominal_step(w: &InvertedPendulum, energy: f64) -> Result<f64, EnergyError> {
    let slope_dz = |dx: f64| rise(w.terrain(), 0.0, dx);
    // E⁺ - E⁻ falls with Δx; find its zero
    let f = |dx: f64| post_impact_energy(w, energy, dx, slope_dz(dx)).map(|e| e - energy);
    let (mut a, mut b) = (0.05 * w.leg, 1.2 * w.leg);
    let (fa, fb) = (f(a)?, f(b)?);
    if fa.signum() == fb.signum() {
        return Err(EnergyError::Walk(format!(
            "no steady step at {energy} J on this slope"
        )));
    }
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if f(m)?.signum() == fa.signum() {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// Walk the NIP across the first gap of its terrain, starting steady at the nominal energy with
/// the stance foot at `start_x`.
pub fn cross_gap(
    w: &InvertedPendulum,
    start_x: f64,
    s: &GapSettings,
) -> Result<GapCrossing, EnergyError> {
    let t = w.terrain().clone();
    let gap = *t
        .gaps
        .first()
        .ok_or_else(|| EnergyError::Walk("the terrain has no gap".into()))?;
    let nominal = nominal_step(w, s.nominal_energy)?;
    // the steady pre-impact state: touching down `nominal` ahead of `start_x` at E_nom
    let mut x = vec![start_x, nominal, 0.0];
    let q =
        crate::energy::pre_impact_state(w, s.nominal_energy, nominal, rise(&t, start_x, nominal))?;
    x[2] = q.dphi[0];
    let mut data = StepData::new(w);
    let settings = Settings::default();
    let mut out = GapCrossing {
        steps: vec![],
        crossed: false,
        fell: false,
        reason: None,
        crossing_step: None,
        energy_after_j: None,
        energy_lost_j: None,
        gap,
    };
    let mut phase = Phase::Nominal;
    let mut prev = start_x;
    for n in 1..=s.max_steps {
        let e_minus = local_energy(w, &x)?;
        let foothold = x[0] + x[1];
        let dz_here = rise(&t, x[0], x[1]);
        let e_plus = post_impact_energy(w, e_minus, x[1], dz_here)?;
        // the longest safe next step from the new stance foot at its energy
        let capture = curve_of_capture(w, e_plus, rise(&t, foothold, 0.5 * w.leg)).unwrap_or(0.0);
        out.steps.push(GapStep {
            step: n,
            phase,
            energy_j: e_minus,
            foothold_x: foothold,
            step_m: foothold - prev,
            capture_dx: Some(capture).filter(|c| c.is_finite()),
        });
        prev = foothold;
        if phase == Phase::Cross {
            out.crossed = true;
            out.crossing_step = Some(n);
            out.energy_after_j = Some(e_plus);
            out.energy_lost_j = Some(e_minus - e_plus);
        }
        // choose the next step from the new stance foot
        let (next, next_phase) = if !out.crossed {
            let need = gap[1] + s.lip_margin - foothold;
            let dz_cross = rise(&t, foothold, need);
            let cp = curve_of_capture(w, e_plus, dz_cross).unwrap_or(0.0);
            if need <= cp - s.capture_margin {
                (need, Phase::Cross)
            } else {
                let eq = curve_of_equal_energy(w, e_plus, rise(&t, foothold, nominal))
                    .unwrap_or(nominal);
                // a short step, or the step onto the near lip if that is closer
                let room = gap[0] - s.lip_margin - foothold;
                let short = (s.short_fraction * eq).min(room);
                if short < 0.05 * w.leg {
                    out.reason = Some(format!(
                        "at {e_plus:.2} J the far lip needs a {need:.3} m step but the curve of capture allows {cp:.3} m, \
                         and there is no room before the gap for another short step"
                    ));
                    break;
                }
                (short, Phase::Accumulate)
            }
        } else if e_plus > s.nominal_energy + 0.05 {
            // right of the curve of equal energy: shed energy
            let eq =
                curve_of_equal_energy(w, e_plus, rise(&t, foothold, nominal)).unwrap_or(nominal);
            (
                (eq + 0.5 * (eq - nominal).abs())
                    .max(nominal)
                    .min(0.95 * capture.max(nominal)),
                Phase::Shed,
            )
        } else {
            (nominal, Phase::Nominal)
        };
        if let Ground::Gap { .. } = t.ground(foothold + next) {
            out.reason = Some(format!(
                "the next foothold {:.3} m would lie in the gap",
                foothold + next
            ));
            out.fell = true;
            break;
        }
        match step(w, &mut data, &x, &[next], None, &settings) {
            Ok(_) => {
                x.copy_from_slice(&data.x_next);
                phase = next_phase;
            }
            Err(ModelError::Fell(f)) => {
                out.fell = true;
                out.reason = Some(f.to_string());
                break;
            }
            Err(e) => return Err(e.into()),
        }
        if out.crossed && phase == Phase::Nominal && n > out.crossing_step.unwrap_or(0) + 2 {
            // back to nominal: record the next touchdown and stop
            let e = local_energy(w, &x)?;
            out.steps.push(GapStep {
                step: n + 1,
                phase,
                energy_j: e,
                foothold_x: x[0] + x[1],
                step_m: x[0] + x[1] - prev,
                capture_dx: None,
            });
            break;
        }
    }
    if !out.crossed && out.reason.is_none() {
        out.reason = Some(format!("no crossing within {} steps", s.max_steps));
    }
    Ok(out)
}

/// The default gap, m, on the default 3° slope (the CGW's slope of Fig 7.1; the thesis gives
/// neither slope nor gap for Fig 7.4). On it the walk is Fig 7.4's in kind, not in numbers (a 3°
/// descent adds too little energy per step for the +4 J of Fig 7.4 in 7 steps): see
/// [`THESIS_SLOPE`] for the terrain that reproduces them.
pub const DEFAULT_GAP: [f64; 2] = [3.0, 3.75];

/// The slope of `footfall gap --thesis`, rad (16°): the terrain under which the walk reproduces
/// Fig 7.4's numbers (7 accumulating steps, the crossing at step 9, ≈ 4.5 J lost crossing,
/// ≈ 10.05 J after). The thesis gives neither the slope nor the gap; its numbers fix them: the
/// walker gains ≈ 4 J (10.5 → 14.5 J) in 7 short steps, so the ground must fall by at least
/// 0.4 l over them (mgl = 10 J), more once the impacts take their share: a steep descent. On this
/// terrain it falls 0.75 l from touchdown 1 to touchdown 8 (7.5 J of potential), the impacts of
/// the short steps take 3.5 J of it, and E⁺ at touchdown 8 is 14.51 J.
///
/// Found by `planner/examples/fig74_search.rs`: walks of [`walk_gap`] from 10.5 J on a grid of
/// slopes 4-25° (1°), near lips 1-4 m (0.25 m) and widths 0.3-1.75 m (0.05 m), then 14-18°
/// (0.25°), 3-4.5 m (0.05 m), 0.8-1.2 m (0.01 m), keeping the walks with 7 accumulating steps and
/// the crossing at step 9 and ranking them by the distance of the crossing's (E⁻, E⁺) from
/// (14.5 J, 10.05 J). Every top-ranked walk lies at 15.75-16.5°; the energies depend on the slope
/// and the far lip, barely on the near lip (it only bounds the room for short steps).
pub const THESIS_SLOPE: f64 = 16.0 * std::f64::consts::PI / 180.0;
/// The gap of `footfall gap --thesis`, m (see [`THESIS_SLOPE`] for how it was found). At 16° and
/// this near lip the walk crosses at step 9 for far lips from 4.41 m up to 4.713 m (0.01 m and
/// 0.0025 m grids); the crossing's E⁺ falls from 12.6 J to 10.18 J over that range (its floor is set by
/// [`GapSettings::capture_margin`]: the crossing lands that much short of the curve of capture,
/// not on it). 4.70 m is 1.3 cm inside the range's end: E⁻ 14.51 J, 4.24 J lost, E⁺ 10.28 J.
pub const THESIS_GAP: [f64; 2] = [3.75, 4.70];
/// The default nominal pre-impact energy, J.
pub const DEFAULT_ENERGY: f64 = 10.5;
/// The terrain's profile runs from x = -5 to x = 30 m; the walk starts with the stance foot at 0.
pub const PROFILE: [[f64; 2]; 2] = [[-5.0, 0.0], [30.0, 0.0]];
pub const START_X: f64 = 0.0;

/// The thesis' Fig 7.4 numbers.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ThesisNumbers {
    pub accumulate_steps: usize,
    pub crossing_step: usize,
    pub energy_lost_j: f64,
    pub energy_after_j: f64,
}

pub const THESIS: ThesisNumbers = ThesisNumbers {
    accumulate_steps: 7,
    crossing_step: 9,
    energy_lost_j: 4.5,
    energy_after_j: 10.05,
};

impl Phase {
    /// The phase's tag, as serialized.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Nominal => "nominal",
            Phase::Accumulate => "accumulate",
            Phase::Cross => "cross",
            Phase::Shed => "shed",
        }
    }
}

/// Everything a gap crossing of Fig 7.4 reports: the walk ([`GapCrossing`], its keys inline)
/// and its setting. The JSON keys are the field names.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GapReport {
    pub case: GapCase,
    pub slope_rad: f64,
    pub nominal_energy_j: f64,
    pub nominal_step_m: f64,
    pub start_x_m: f64,
    pub mgl_j: f64,
    pub leg_m: f64,
    #[serde(flatten)]
    pub crossing: GapCrossing,
    pub accumulate_steps: usize,
    pub shed_steps: usize,
    pub settings: GapSettings,
    pub thesis: ThesisNumbers,
    /// The NIP at each touchdown of the walk, pre-impact with both feet down (D⁻¹ of the step
    /// that led there on the gap's terrain), for the figure; `None` where D⁻¹ fails. Not in the
    /// JSON.
    #[serde(skip)]
    pub touchdown_figures: Vec<Option<StickFigure>>,
}

impl GapReport {
    /// One sentence on the outcome.
    pub fn outcome(&self) -> String {
        let r = &self.crossing;
        match (r.crossed, r.fell, &r.reason) {
            (true, false, _) => format!(
                "crossed the gap at step {}",
                r.crossing_step
                    .map_or_else(|| "?".into(), |n| n.to_string())
            ),
            (_, true, Some(why)) => format!("fell: {why}"),
            (_, true, None) => "fell".to_string(),
            (false, false, Some(why)) => format!("did not cross: {why}"),
            (false, false, None) => format!(
                "did not cross: the walk stopped after {} steps (the rule's limit is {})",
                r.steps.len(),
                self.settings.max_steps
            ),
        }
    }
}

/// The terrain of Fig 7.4: the flat [`PROFILE`] plus the slope, with one gap.
pub fn gap_terrain(
    slope: f64,
    gap: [f64; 2],
) -> Result<Terrain, footfall_model::terrain::TerrainError> {
    let text = format!(
        "name = \"gap\"\nprofile = [[{:?}, {:?}], [{:?}, {:?}]]\nslope = {slope:?}\ngaps = [[{:?}, {:?}]]\n",
        PROFILE[0][0], PROFILE[0][1], PROFILE[1][0], PROFILE[1][1], gap[0], gap[1]
    );
    Terrain::from_toml_str(&text)
}

/// The report of a walk `r` of `nip` from [`START_X`] at the nominal `energy` (steady step
/// `nominal`, m) on `slope`.
pub fn gap_report(
    nip: &InvertedPendulum,
    slope: f64,
    energy: f64,
    nominal: f64,
    settings: GapSettings,
    r: GapCrossing,
) -> GapReport {
    let count = |p: Phase| r.steps.iter().filter(|s| s.phase == p).count();
    let walker = AnyWalker::Nip(nip.clone());
    let touchdown_figures = r
        .steps
        .iter()
        .map(|s| {
            let x = [s.foothold_x - s.step_m, s.step_m, 0.0];
            section_figure(&walker, &x).ok()
        })
        .collect();
    GapReport {
        case: GapCase::Given,
        slope_rad: slope,
        nominal_energy_j: energy,
        nominal_step_m: nominal,
        start_x_m: START_X,
        mgl_j: nip.mgl(),
        leg_m: nip.leg,
        accumulate_steps: count(Phase::Accumulate),
        shed_steps: count(Phase::Shed),
        crossing: r,
        settings,
        thesis: THESIS,
        touchdown_figures,
    }
}

/// Why a walk over a gap could not be set up or run. Not crossing, or falling, is a result
/// ([`GapCrossing`]), not an error. The messages name the `footfall gap` options the values come
/// from.
#[derive(Debug, thiserror::Error)]
pub enum GapError {
    #[error("--gap {0},{1}: the near lip x0 must be less than the far lip x1 (m)")]
    Order(f64, f64),
    #[error(
        "--gap {0},{1}: the gap must lie ahead of the walker's start (x = {START_X} m) and before \
         the end of the terrain (x = {end} m)",
        end = PROFILE[1][0]
    )]
    Outside(f64, f64),
    #[error("building the gap terrain")]
    Terrain(#[source] TerrainError),
    #[error("building the thesis NIP")]
    Model(#[source] ModelError),
    #[error(
        "--energy must be a number of joules above mgl = {mgl} J (below it the NIP cannot vault over \
         its stance foot), got {energy}"
    )]
    Energy { energy: f64, mgl: f64 },
    #[error("finding the steady step at {energy} J on {}", describe_slope(*.slope))]
    Nominal {
        energy: f64,
        slope: f64,
        #[source]
        source: EnergyError,
    },
    #[error(
        "--gap {},{}: the walker's first touchdown is at x = {first:.3} m (a steady {nominal:.3} m step \
         from x = {START_X} m at {energy} J); the near lip must lie beyond {beyond:.3} m",
        fmt_num(.gap[0]),
        fmt_num(.gap[1])
    )]
    FirstTouchdown {
        gap: [f64; 2],
        first: f64,
        nominal: f64,
        energy: f64,
        beyond: f64,
    },
    #[error("walking over the gap [{}, {}] m at {energy} J", fmt_num(.gap[0]), fmt_num(.gap[1]))]
    Walk {
        gap: [f64; 2],
        energy: f64,
        #[source]
        source: EnergyError,
    },
}

/// A gap the walk can meet: x0 < x1, ahead of the stance foot at the start, before the end of
/// the terrain profile.
pub fn check_gap([x0, x1]: [f64; 2]) -> Result<(), GapError> {
    if x0 >= x1 {
        return Err(GapError::Order(x0, x1));
    }
    if x0 <= START_X || x1 >= PROFILE[1][0] {
        return Err(GapError::Outside(x0, x1));
    }
    Ok(())
}

/// Which walk a [`GapReport`] is: Fig 7.4's own terrain ([`walk_thesis_gap`]) or one given by
/// its slope, gap and energy ([`walk_gap`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapCase {
    /// [`THESIS_SLOPE`], [`THESIS_GAP`], [`DEFAULT_ENERGY`]: reproduces Fig 7.4's numbers.
    Thesis,
    /// The caller's slope, gap and energy.
    Given,
}

/// Fig 7.4 with its numbers: [`walk_gap`] on [`THESIS_SLOPE`] towards [`THESIS_GAP`] from
/// [`DEFAULT_ENERGY`] (10.5 J, the thesis' "energy = 10.5J at steady state").
///
/// ```
/// let r = footfall_planner::gap::walk_thesis_gap().unwrap();
/// assert_eq!(r.crossing.crossing_step, Some(9));
/// ```
pub fn walk_thesis_gap() -> Result<GapReport, GapError> {
    let mut r = walk_gap(THESIS_SLOPE, THESIS_GAP, DEFAULT_ENERGY)?;
    r.case = GapCase::Thesis;
    Ok(r)
}

/// Fig 7.4: the thesis NIP walks from [`START_X`] at the nominal pre-impact `energy`, J, down
/// `slope` (rad) towards `gap` and crosses it by energy management, if it can. The gap must be
/// one the walk can meet ([`check_gap`]) beyond the first steady touchdown, and the energy above
/// mgl.
pub fn walk_gap(slope: f64, gap: [f64; 2], energy: f64) -> Result<GapReport, GapError> {
    check_gap(gap)?;
    let t = gap_terrain(slope, gap).map_err(GapError::Terrain)?;
    let nip = InvertedPendulum::thesis(t).map_err(GapError::Model)?;
    if !energy.is_finite() || energy <= nip.mgl() {
        let mgl = nip.mgl();
        return Err(GapError::Energy { energy, mgl });
    }
    let nominal = nominal_step(&nip, energy).map_err(|source| GapError::Nominal {
        energy,
        slope,
        source,
    })?;
    let settings = GapSettings {
        nominal_energy: energy,
        ..Default::default()
    };
    // the walk starts touching down a steady step ahead of the start: that foothold must be solid
    let first = START_X + nominal;
    if gap[0] <= first + settings.lip_margin {
        return Err(GapError::FirstTouchdown {
            gap,
            first,
            nominal,
            energy,
            beyond: first + settings.lip_margin,
        });
    }
    let r = cross_gap(&nip, START_X, &settings).map_err(|source| GapError::Walk {
        gap,
        energy,
        source,
    })?;
    Ok(gap_report(&nip, slope, energy, nominal, settings, r))
}
