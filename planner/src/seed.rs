//! Seeding newly perceived terrain by energy management (thesis 6.2, Fig 6.1, 6.6).
//!
//! SLQ is local: it needs a seed U* = [u*_0 … u*_N-1] that walks (4.2.1 step 1). Once per step
//! the planner keeps the N-1 steps it already optimized (Fig 6.6 (5)) and needs one or more new
//! steps over the terrain just perceived (Fig 6.6 (2)). [`seed_horizon`] stitches the two: it
//! executes the previous plan's remaining controls from the measured section state through the
//! Poincaré map P (4.7), then chooses the controls of every new step by the energy method
//! (Ch. 5, 6.1) and rolls each one out through P, so the returned seed is dynamically feasible by
//! construction.
//!
//! # The choice of a new step
//!
//! For the walkers with massive legs the foothold is not a control: it is where the swing leg,
//! driven by the step's controls, meets the ground. So the energy method is applied to the
//! *outcomes* of a small family of candidate controls around the nominal ones
//! ([`candidates`]: the CGW's toe impulses u_I1 / u_I2 (4.1) and hip-PD stiffness, the 5-link's
//! step length, swing-leg length at touchdown and torso gain (7.1), (7.2), the NIP's step), each
//! rolled out once through P:
//!
//! - **Left of the curve of capture.** The step must not fall, and at its touchdown the walker
//!   must vault over the new stance foot. The latter is checked on the reduced-order model of
//!   Fig 6.2 / 6.3 (b)-(c): after the model's own impact map M the walker, taken as rigid,
//!   rotates about the new foot with kinetic energy 𝒯⁺ and its centre of mass at r_c from the
//!   foot; it passes the vertical iff 𝒯⁺ > M g (|r_c| - z_c) ([`capture_margin`]). For the NIP
//!   this is exactly the curve of capture E⁺ = mgl of (5.7). On top of that, every candidate must
//!   survive [`SeedSettings::lookahead`] further steps under the nominal controls (the massive
//!   swing leg exchanges energy with the body, which the rigid model ignores, phases (a), (d)).
//! - **Where the foot may land.** Not in a gap or within [`SeedSettings::lip_margin`] of its
//!   lips, not within [`SeedSettings::edge_margin`] of a vertical face or slope break (a box's
//!   corners).
//! - **Relative to the curve of equal energy.** Each step either accumulates (E_[n+1] > E_[n]:
//!   left of the curve of equal energy, a short or pushed step), keeps, or sheds energy (a long or
//!   braked step) (5.9), (5.10). The seeder picks the candidate whose pre-impact energy comes
//!   closest to a target: the nominal energy, raised ahead of what needs energy
//!   ([`energy_target`]): a rise of h needs M g h more (the local energy drops by that much on
//!   stepping up), and a gap or a rise gets [`SeedSettings::accumulate_j`] on top, for the long or
//!   high step. After the obstacle the target falls back to nominal and the walker sheds the
//!   surplus.
//!
//! Candidates are tried best first; when none of a step's candidates survives, the seeder backs
//! up one new step and takes that step's next candidate (a depth-first search over the new
//! steps), within [`SeedSettings::max_rollouts`] evaluations of P and, in real time, by
//! [`SeedSettings::deadline`]. The prefix is never changed. A step's candidates are rolled out
//! on [`SeedSettings::threads`] threads; the search over them is sequential.
//!
//! **Climbing** (the 5-link, [`SeedSettings::climb`]). A rise needs M g h more than the walker
//! can carry at its gait's speed: on a 4-5 cm box the step onto it lands, and the walker falls
//! back over its heel (issue 11's box stops). Where the profile rises more than
//! [`CLIMB_MIN_RISE_M`] within [`SeedSettings::obstacle_range_m`] ahead ([`climbs`]), a step whose
//! own candidates are all spent gets the [`climbing_candidates`] (the swing leg lands bent, and
//! the new stance knee straightening under the walker lifts it: the thesis' bent knee at impact),
//! and a lookahead step whose nominal controls do not walk takes the first climbing candidate
//! that does and lands clear of edges.
//!
//! Energies are *local*: 𝒯 + 𝒰 with the potential measured from the stance foot's height
//! (as the NIP's in Ch. 5), so that walking on a slope or on top of a box at constant speed keeps
//! a constant energy.

use footfall_model::gait::Gait;
use footfall_model::models::ModelKind;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::terrain::Ground;
use footfall_model::{Fall, FullState, ModelError, Terrain, Walker};

/// What the seeder needs to know besides the walker and the terrain.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SeedSettings {
    /// The nominal controls new steps vary around and the lookahead walks with. `None`: the last
    /// control of the prefix, or the walker's passive controls without a prefix.
    pub nominal_u: Option<Vec<f64>>,
    /// The nominal local pre-impact energy, J. `None`: that of the state after the prefix.
    pub nominal_energy: Option<f64>,
    /// Steps under the nominal controls each candidate must survive (0: the step alone).
    pub lookahead: usize,
    /// Minimum reduced-order capture margin 𝒯⁺ - M g (|r_c| - z_c) at every new touchdown, J.
    pub capture_margin_j: f64,
    /// Keep footholds this far from gap lips, m.
    pub lip_margin: f64,
    /// Keep gaps this far from a foothold on either side, m: the next swing passes its foot
    /// lowest under the hip, right over the foothold (the straight-legged CGW's foot is within
    /// about 5 mm of the ground over ±0.12 m of it), so a foothold just past a gap drops the
    /// next swing into it. 0 for walkers whose knee lifts the foot.
    pub swing_margin: f64,
    /// Keep footholds this far from vertical faces and slope breaks, m.
    pub edge_margin: f64,
    /// How far ahead of a foothold obstacles raise the energy target, m.
    pub obstacle_range_m: f64,
    /// Extra energy wanted ahead of a gap or a rise (on top of M g h), J.
    pub accumulate_j: f64,
    /// Weight of the controls' deviation from nominal against 1 J of energy error.
    pub control_weight: f64,
    /// Where the ground rises ahead ([`climbs`]), try the [`climbing_candidates`] at a new step
    /// after its own and in the lookahead when the nominal step does not walk (the 5-link's;
    /// the other models have none). `false`: the candidates and lookahead of before.
    pub climb: bool,
    /// Largest number of evaluations of P for the new steps (candidates and lookahead).
    pub max_rollouts: usize,
    /// The search gives up at this instant ([`SeedError::OutOfTime`]); `None`: only
    /// [`SeedSettings::max_rollouts`] bounds it. A real-time planner's seed that comes later
    /// than the touchdowns it starts with is of no use to the robot (the MPC's
    /// [`crate::mpc::MpcSettings::seed_time_limit`]).
    #[serde(skip)]
    pub deadline: Option<std::time::Instant>,
    /// Threads that evaluate a new step's candidates (one rollout each, independent): the
    /// machine's cores by default; 1 evaluates them on the caller's thread. The seed does not
    /// depend on it.
    pub threads: usize,
    /// Integrator settings of P.
    pub poincare: Settings,
}

impl Default for SeedSettings {
    fn default() -> Self {
        SeedSettings {
            nominal_u: None,
            nominal_energy: None,
            lookahead: 2,
            capture_margin_j: 0.0,
            lip_margin: 0.03,
            swing_margin: 0.0,
            edge_margin: 0.03,
            obstacle_range_m: 1.2,
            accumulate_j: 1.0,
            control_weight: 0.2,
            climb: true,
            max_rollouts: 2000,
            deadline: None,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            poincare: Settings::default(),
        }
    }
}

impl SeedSettings {
    /// Settings about a period-one gait: its controls are nominal and its energy is taken at its
    /// pre-impact state on `terrain` (where the plan walks).
    pub fn for_gait<W: Walker>(w: &W, gait: &Gait) -> SeedSettings {
        SeedSettings {
            nominal_u: Some(gait.u.clone()),
            nominal_energy: local_energy(w, &gait.x).ok(),
            swing_margin: if w.kind() == ModelKind::Cgw {
                CGW_SWING_MARGIN_M
            } else {
                0.0
            },
            poincare: seed_poincare(w.kind()),
            max_rollouts: match w.kind() {
                ModelKind::FiveLink => FIVE_LINK_SEED_ROLLOUTS,
                ModelKind::Cgw | ModelKind::Nip => SeedSettings::default().max_rollouts,
            },
            ..SeedSettings::default()
        }
    }
}

/// The 5-link's [`SeedSettings::max_rollouts`] (the other models': 2000). At about 0.17 ms an
/// evaluation (at [`FIVE_LINK_SEED_RTOL`]) a failing 5-link search ran its 2000 evaluations in
/// 300-340 ms, against a real-time replan's deadline of about 340 ms (0.75 of a 0.45 s step):
/// the plan that followed it came late (BENCHMARKS.md, stop 36, 1 miss in courses 51-100).
/// At 1700 it ends about 50 ms sooner. Of the 1 371 searches of generated courses 1-50 the
/// largest that found a seed took 1 616 evaluations (the next 1 002), so a search that
/// finds one is not cut, in either clock, and lockstep walks keep their footholds (stop 37).
pub const FIVE_LINK_SEED_ROLLOUTS: usize = 1700;

/// The integrator tolerance of the 5-link's seed search (relative; absolute 1e-2 of it). The
/// search only judges candidates (where a foot lands, the energy, the capture margin), and at
/// 1e-6 a 5-link rollout takes 50 instead of 197 Dormand–Prince steps (0.17 against 0.59 ms at
/// the gait) and ends within 1.3e-5 of the exact section state: its verdicts are those of the
/// default tolerance (`planner/tests/seed.rs`), and SLQ rolls the seed's controls out again
/// at the default tolerance. The CGW's search keeps the default (its rollout is 0.1 ms and
/// looser tolerances take it below 0.08 ms at most).
pub const FIVE_LINK_SEED_RTOL: f64 = 1e-6;

/// The integrator settings of a seed search for `kind` ([`FIVE_LINK_SEED_RTOL`]).
pub fn seed_poincare(kind: ModelKind) -> Settings {
    crate::foothold_problem::default_but_five_link_at(kind, FIVE_LINK_SEED_RTOL)
}

/// The CGW's [`SeedSettings::swing_margin`], m.
pub const CGW_SWING_MARGIN_M: f64 = 0.0;

/// How a new step manages energy relative to the curve of equal energy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SeedPhase {
    /// A step of the previous plan, executed as it was.
    Prefix,
    /// E_[n+1] > E_[n]: left of the curve of equal energy.
    Accumulate,
    /// |E_[n+1] - E_[n]| within 0.1 % of the nominal energy.
    Keep,
    /// E_[n+1] < E_[n]: right of the curve of equal energy.
    Shed,
}

/// A seed for SLQ: controls u*_0..N-1 and the states they roll out to.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Seed {
    /// Controls u*_0..N-1; the first `prefix.len()` are the prefix.
    pub u: Vec<Vec<f64>>,
    /// Pre-impact section states x_0..N (x_0 as given).
    pub x: Vec<Vec<f64>>,
    /// Footholds x_stance + step of x_1..N, m.
    pub footholds: Vec<f64>,
    /// Local pre-impact energies of x_1..N, J.
    pub energy: Vec<f64>,
    /// What each step does with the energy.
    pub phase: Vec<SeedPhase>,
    /// Reduced-order capture margin at each touchdown x_1..N under the next step's controls
    /// (the nominal ones after the last), J: positive = left of the curve of capture.
    pub capture_margin_j: Vec<f64>,
    /// The curve of capture at each touchdown x_1..N under the same controls, as an energy
    /// ([`capture_energy`]; NaN where it has none), J: the margin is positive where the
    /// touchdown's energy (the walker's, not the local one of `energy`) is above it.
    pub capture_energy_j: Vec<f64>,
    /// The energy target each new step aimed at (NaN for prefix steps), J.
    pub energy_target: Vec<f64>,
    /// Evaluations of P spent on the new steps.
    pub rollouts: usize,
}

impl Seed {
    /// The controls as SLQ's seed U* ([`crate::slq::solve`]'s `u_init`).
    pub fn controls(&self) -> Vec<nalgebra::DVector<f64>> {
        self.u
            .iter()
            .map(|u| nalgebra::DVector::from_column_slice(u))
            .collect()
    }
}

/// Why no seed could be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SeedError {
    #[error("bad seed input: {0}")]
    Input(String),
    #[error("the previous plan's control {step} does not walk from its state: {source}")]
    PrefixFalls {
        step: usize,
        #[source]
        source: ModelError,
    },
    #[error("no feasible step {step}: {reason}")]
    NoFeasibleStep { step: usize, reason: String },
    #[error("no seed within {rollouts} evaluations of P (stuck at step {step}: {reason})")]
    Budget {
        rollouts: usize,
        step: usize,
        reason: String,
    },
    #[error(
        "no seed in the time given ({rollouts} evaluations of P; stuck at step {step}: {reason})"
    )]
    OutOfTime {
        rollouts: usize,
        step: usize,
        reason: String,
    },
    /// The start state is not a state of the walker.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Local energy 𝒯 + 𝒰 - M g z_stance of a section state, J.
pub fn local_energy<W: Walker>(w: &W, x: &[f64]) -> Result<f64, ModelError> {
    let mut q = FullState::<f64>::zeros(w.chain().dof());
    w.unproject(x, &mut q)?;
    Ok(local_energy_of(w, &q))
}

fn local_energy_of<W: Walker>(w: &W, q: &FullState<f64>) -> f64 {
    let ch = w.chain();
    w.energy(q) - ch.total_mass() * ch.gravity() * q.base[1]
}

/// The reduced-order capture margin of a pre-impact section state x under the controls u of the
/// step it starts (Fig 6.2, 6.3 (b)-(c)): after the impact map M(D⁻¹(x), u), the walker taken
/// rigid rotates about its new stance foot; with kinetic energy 𝒯⁺ and centre of mass r_c from
/// the foot it passes over the foot iff 𝒯⁺ > M g (|r_c| - z_c). Returns 𝒯⁺ - M g (|r_c| - z_c),
/// J; for the NIP it is E⁺ - mgl, the curve of capture (5.7).
pub fn capture_margin<W: Walker>(w: &W, x: &[f64], u: &[f64]) -> Result<f64, ModelError> {
    let n = w.chain().dof();
    let mut q = FullState::<f64>::zeros(n);
    w.unproject(x, &mut q)?;
    let mut plus = FullState::<f64>::zeros(n);
    Ok(capture_margin_of(w, &q, u, &mut plus))
}

/// [`capture_margin`] of the pre-impact state q, with `plus` as scratch for the post-impact one.
fn capture_margin_of<W: Walker>(
    w: &W,
    q: &FullState<f64>,
    u: &[f64],
    plus: &mut FullState<f64>,
) -> f64 {
    let n = w.chain().dof();
    w.impact(q, u, plus);
    let ch = w.chain();
    let m = ch.total_mass();
    let (mut cx, mut cz) = (0.0, 0.0);
    for (a, l) in ch.links().iter().enumerate() {
        let p = ch.com(plus.base, &plus.phi[..n], a);
        cx += l.mass * (p[0] - plus.base[0]);
        cz += l.mass * (p[1] - plus.base[1]);
    }
    let (cx, cz) = (cx / m, cz / m);
    let t = ch.kinetic_energy([0.0; 2], &plus.phi[..n], &plus.dphi[..n]);
    t - m * ch.gravity() * ((cx * cx + cz * cz).sqrt() - cz)
}

/// The curve of capture at a touchdown, as an energy (5.1 (5.7), 6.1 (6.3)): the least
/// pre-impact energy with which the walker, in the pre-impact configuration of section state x
/// and moving as x does (its joint rates scaled by s ≥ 0), still passes over its new stance foot
/// under the controls u of the step it starts, i.e. where [`capture_margin`] is 0. It is the
/// walker's energy 𝒯 + 𝒰 (as [`Walker::energy`], on the scale of a plan's predicted energies),
/// so x lies left of the curve of capture iff its own energy is above it. For the NIP it is the
/// energy E⁻ at which a step to x's foothold lands exactly on the curve of capture (E⁺ = mgl);
/// for the walkers with massive legs it is the seeder's reduced-order model of Fig 6.2 / 6.3,
/// as [`seed_horizon`] judges its candidates with.
///
/// The impact map is linear in the pre-impact rates and affine with the controls' impulses, so
/// 𝒯⁺ and the margin are a quadratic a s² + b s + c of s with a ≥ 0: the root is taken from the
/// margin at s = 0, 1, 2 and checked at the root, with a bisection where the check fails. At
/// s = 0 the energy is the potential alone when the margin is not negative there (the impulses
/// alone carry the walker over). `None` when x does not rebuild or no s up to 2¹⁰ gives a
/// non-negative margin (a walker at rest with no push).
pub fn capture_energy<W: Walker>(w: &W, x: &[f64], u: &[f64]) -> Option<f64> {
    let n = w.chain().dof();
    let mut q = FullState::<f64>::zeros(n);
    w.unproject(x, &mut q).ok()?;
    let mut scaled = q;
    let mut plus = FullState::<f64>::zeros(n);
    let mut at = |s: f64, scaled: &mut FullState<f64>| {
        for i in 0..n {
            scaled.dphi[i] = s * q.dphi[i];
        }
        capture_margin_of(w, scaled, u, &mut plus)
    };
    let c = at(0.0, &mut scaled);
    if c >= 0.0 {
        return Some(w.energy(&scaled));
    }
    let (m1, m2) = (at(1.0, &mut scaled), at(2.0, &mut scaled));
    // margin(s) = a s² + b s + c through s = 0, 1, 2
    let a = 0.5 * (m2 - 2.0 * m1 + c);
    let b = m1 - c - a;
    let disc = b * b - 4.0 * a * c;
    let root = (a > 0.0 && disc >= 0.0).then(|| (-b + disc.sqrt()) / (2.0 * a));
    let tol = 1e-9 * c.abs().max(1.0);
    let s = match root {
        Some(s) if s.is_finite() && at(s, &mut scaled).abs() <= tol => s,
        _ => {
            // bracket the root, then bisect: the least s found with a margin not negative
            let (mut lo, mut hi) = (0.0, 1.0);
            while at(hi, &mut scaled) < 0.0 {
                lo = hi;
                hi *= 2.0;
                if hi > 1024.0 {
                    return None;
                }
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if at(mid, &mut scaled) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            hi
        }
    };
    at(s, &mut scaled);
    Some(w.energy(&scaled))
}

/// The pre-impact energy to aim at for a touchdown at `foothold` (see the module docs): the
/// nominal energy, plus M g h for the highest rise h within `obstacle_range_m` ahead, plus
/// `accumulate_j` when a gap or a rise of more than 5 mm lies in that range.
pub fn energy_target<W: Walker>(w: &W, foothold: f64, nominal: f64, s: &SeedSettings) -> f64 {
    energy_target_from(w, None, foothold, nominal, s)
}

/// [`energy_target`] for a touchdown at `foothold` from the stance foot at `stance` (when
/// known): a landing Δz lower than its stance gains M g Δz when the next step's potential is
/// measured from the new foot, so the touchdown aims that much lower, M g Δz shed ahead of the
/// drop (the mirror of the M g h raised ahead of a rise).
pub fn energy_target_from<W: Walker>(
    w: &W,
    stance: Option<f64>,
    foothold: f64,
    nominal: f64,
    s: &SeedSettings,
) -> f64 {
    let t = w.terrain();
    let (a, b) = (foothold, foothold + s.obstacle_range_m);
    let gap_ahead = t.gaps.iter().any(|g| g[1] > a && g[0] < b);
    let rise = max_rise(t, a, b);
    let ch = w.chain();
    let mg = ch.total_mass() * ch.gravity();
    let drop = stance.map_or(0.0, |st| profile(t, st) - profile(t, foothold));
    let mut target = nominal + mg * rise.max(0.0) - mg * drop.max(0.0);
    if gap_ahead || rise > 0.005 {
        target += s.accumulate_j;
    }
    target
}

/// The highest point of the profile over (a, b] above the profile at a, m (the slope term
/// excluded: walking down a slope is not an obstacle).
fn max_rise(t: &Terrain, a: f64, b: f64) -> f64 {
    let base = profile(t, a);
    profile_over(t, a, b).fold(0.0f64, |m, z| m.max(z - base))
}

/// The profile's heights (the slope term excluded) at its points over (a, b] and at b.
fn profile_over(t: &Terrain, a: f64, b: f64) -> impl Iterator<Item = f64> + '_ {
    t.profile
        .iter()
        .filter(move |p| p[0] > a && p[0] <= b)
        .map(|p| p[1])
        .chain(std::iter::once(profile(t, b)))
}

/// Whether the profile (the slope term excluded) drops more than 5 mm below its height at `a`
/// somewhere over (a, b]: a step down or a ramp down from the stance foot at `a` or ahead.
pub fn descends(t: &Terrain, a: f64, b: f64) -> bool {
    let base = profile(t, a);
    profile_over(t, a, b).any(|z| base - z > 0.005)
}

/// The terrain's height at x without the slope term.
fn profile(t: &Terrain, x: f64) -> f64 {
    t.height(x) + x * t.slope.tan()
}

/// Why a foothold is not acceptable, if it is not.
fn foothold_problem(t: &Terrain, f: f64, s: &SeedSettings) -> Option<String> {
    if let Ground::Gap { x0, x1, .. } = t.ground(f) {
        return Some(format!("foothold {f:.3} m in the gap [{x0}, {x1}]"));
    }
    let margin = s.lip_margin.max(s.swing_margin);
    for g in &t.gaps {
        if f > g[0] - margin && f < g[1] + margin {
            return Some(format!(
                "foothold {f:.3} m within {margin} m of the gap [{}, {}]",
                g[0], g[1]
            ));
        }
    }
    for k in t.kinks() {
        if (f - k).abs() < s.edge_margin {
            return Some(format!(
                "foothold {f:.3} m within {} m of the edge at {k} m",
                s.edge_margin
            ));
        }
    }
    None
}

/// The candidate controls of a new step around the nominal ones, most nominal first: an
/// "energy knob" per model plus a second axis (see the module docs).
///
/// - CGW, u = [u_I1, u_I2, kp1, kp2, kd1, kd2]: knob η ∈ [-1, 0.5]; η < 0 brakes with the
///   front-toe impulse u_I1 = -1.5 η N s (sheds), η > 0 scales the rear-toe push
///   u_I2 (1 + 0.4 η) (adds; an absolute 2 η N s when the nominal push is zero); then a
///   stronger shedding family s ∈ {0.6, 1, 1.5} that brakes u_I1 = 1.5 s and pushes less,
///   u_I2 (1 - 0.4 s) (after a step down, or on a ramp down, the walker must lose the M g Δz it
///   gains, more than braking alone removes); all times hip-PD stiffness
///   kp1 = kp2 ∈ {nominal, 30, 100}, kd = kp / 10 (more where the ground descends:
///   [`candidates_for`]).
/// - 5-link, u = [Kp3, Kp4, Kd3, Kd4, l_step, l_swing]: l_step nominal ± 0.03 / 0.06 / 0.1 m,
///   times l_swing ∈ {nominal, nominal - 0.02}, times Kp3 ∈ {nominal, 1.5 nominal}.
/// - NIP, u = [next_step]: the step scaled by 0.5 .. 1.4.
pub fn candidates(kind: ModelKind, u_nom: &[f64]) -> Vec<Vec<f64>> {
    candidates_for(kind, u_nom, false)
}

/// [`candidates`] for a step with the ground descending from its stance foot or ahead of it
/// (`descent`, see [`descends`]): then the CGW also gets the stiff swing
/// ([`CGW_STIFF_SWING_KP`]) with every knob and the strongest shedding (s = 2) with every
/// stiffness, after the others. Without a descent, and for the other models, the candidates are
/// those of [`candidates`].
pub fn candidates_for(kind: ModelKind, u_nom: &[f64], descent: bool) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    match kind {
        ModelKind::Cgw if u_nom.len() == 6 => {
            // η ≤ -10: shed -η - 10 of the brake-and-push-less family
            let knobs = [
                0.0, -0.15, 0.1, -0.35, 0.25, -0.6, 0.5, -1.0, -10.6, -11.0, -11.5,
            ];
            let stiff = [None, Some(30.0), Some(100.0)];
            let mut family: Vec<(Option<f64>, f64)> = stiff
                .iter()
                .flat_map(|&k| knobs.iter().map(move |&e| (k, e)))
                .collect();
            if descent {
                family.extend(stiff.iter().map(|&k| (k, -12.0)));
                family.extend(
                    knobs
                        .iter()
                        .chain(std::iter::once(&-12.0))
                        .map(|&e| (Some(CGW_STIFF_SWING_KP), e)),
                );
            }
            for (k, eta) in family {
                let mut u = u_nom.to_vec();
                if eta <= -10.0 {
                    // shed: brake the front toe and push less with the rear one (after a
                    // step down the surplus M g h is more than braking alone removes)
                    let shed = -eta - 10.0;
                    u[0] = u_nom[0] + 1.5 * shed;
                    u[1] = u_nom[1] * (1.0 - 0.4 * shed);
                } else if eta < 0.0 {
                    u[0] = u_nom[0] - 1.5 * eta;
                } else if u_nom[1] > 0.0 {
                    u[1] = u_nom[1] * (1.0 + 0.4 * eta);
                } else {
                    u[1] = 2.0 * eta;
                }
                if let Some(kp) = k {
                    u[2] = kp;
                    u[3] = kp;
                    u[4] = 0.1 * kp;
                    u[5] = 0.1 * kp;
                }
                out.push(u);
            }
        }
        ModelKind::FiveLink if u_nom.len() == 6 => {
            let steps = [0.0, -0.03, 0.03, -0.06, 0.06, -0.1, 0.1];
            for kp3 in [1.0, 1.5] {
                for dl in [0.0, -0.02] {
                    for &ds in &steps {
                        let mut u = u_nom.to_vec();
                        u[0] = u_nom[0] * kp3;
                        u[4] = (u_nom[4] + ds).max(0.1);
                        u[5] = u_nom[5] + dl;
                        out.push(u);
                    }
                }
            }
        }
        ModelKind::Nip if u_nom.len() == 1 => {
            for f in [1.0, 0.85, 1.15, 0.7, 1.3, 0.5, 1.4] {
                out.push(vec![u_nom[0] * f]);
            }
        }
        _ => out.push(u_nom.to_vec()),
    }
    out
}

/// The 5-link's climbing candidates, tried at a step only after every one of [`candidates_for`]
/// has failed there, where the profile rises more than [`CLIMB_MIN_RISE_M`] within
/// [`SeedSettings::obstacle_range_m`] of the step's stance foot ([`climbs`]); empty for the
/// other models. The swing leg lands bent, l_swing ∈ [`CLIMB_L_SWING`] (the thesis' bent knee
/// at impact, 6.1.2, Fig 6.5, 7.4: "this bent knee actually acts as a lift-off"): the new stance
/// knee, position-controlled straight, then extends under the walker and lifts it by
/// (1 - l_swing) of a leg, M g (1 - l_swing) l of energy the nominal 0.97 (a 1.7 cm lift) does not
/// give; the foot also comes down higher over a box's face. Times l_step nominal, ± 0.03 and
/// -0.06 m.
pub fn climbing_candidates(kind: ModelKind, u_nom: &[f64]) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    if kind != ModelKind::FiveLink || u_nom.len() != 6 {
        return out;
    }
    for &ls in &CLIMB_L_SWING {
        for ds in [0.0, -0.03, 0.03, -0.06] {
            let mut u = u_nom.to_vec();
            u[4] = (u_nom[4] + ds).max(0.1);
            u[5] = ls;
            out.push(u);
        }
    }
    out
}

/// The swing-leg lengths at touchdown of [`climbing_candidates`], fractions of the leg (the
/// planner's bounds allow 0.85 .. 0.99).
pub const CLIMB_L_SWING: [f64; 3] = [0.93, 0.9, 0.87];

/// The smallest rise ahead that gives a step [`climbing_candidates`], m.
pub const CLIMB_MIN_RISE_M: f64 = 0.02;

/// Whether the profile (the slope term excluded) rises more than [`CLIMB_MIN_RISE_M`] above its
/// height at `a` somewhere over (a, b]: a box or a step up from the stance foot at `a` or ahead.
pub fn climbs(t: &Terrain, a: f64, b: f64) -> bool {
    max_rise(t, a, b) > CLIMB_MIN_RISE_M
}

/// Whether the touchdown x (pre-impact) lands more than [`CLIMB_MIN_RISE_M`] above its stance
/// foot (the slope term excluded).
fn steps_up(t: &Terrain, x: &[f64]) -> bool {
    profile(t, x[0] + x[1]) - profile(t, x[0]) > CLIMB_MIN_RISE_M
}

/// The stiffest hip PD among the CGW's candidates, N m/rad (kd a tenth of it): the swing leg
/// then follows the nominal swing closely, so on a ramp or after a step down its foot still comes
/// down fast at touchdown (issue 11: from the recorded stops at 4° ramps and 4 cm steps down the
/// softer gains' touchdowns come down at 0.05-0.2 m/s and the sim misses them when the ground is
/// 3 mm lower; at 300 they come down at 0.25-0.86 m/s and land within 4 cm of the planned
/// foothold with the ground 3 mm higher or lower).
pub const CGW_STIFF_SWING_KP: f64 = 300.0;

/// The controls a lookahead step may use when the nominal ones do not walk (where the ground
/// descends from the step's stance foot or ahead, [`descends`]), tried in order:
/// none but the nominal for the 5-link and the NIP; for the CGW the stiff swing
/// ([`CGW_STIFF_SWING_KP`]) with the nominal impulses, then with the shedding brake (s = 1 of
/// [`candidates`]). After a step down or on a ramp the nominal (passive) swing grazes its next
/// touchdown from a state the stiff swing walks on from, so the lookahead with the nominal
/// controls alone rejected candidates that have a continuation (issue 11's stops).
fn lookahead_controls(kind: ModelKind, u_nom: &[f64]) -> Vec<Vec<f64>> {
    if kind != ModelKind::Cgw || u_nom.len() != 6 {
        return Vec::new();
    }
    let kp = CGW_STIFF_SWING_KP;
    let stiff = |u0: f64, u1: f64| vec![u0, u1, kp, kp, 0.1 * kp, 0.1 * kp];
    vec![
        stiff(u_nom[0], u_nom[1]),
        stiff(u_nom[0] + 1.5, u_nom[1] * 0.6),
    ]
}

/// Normalized distance of a candidate from the nominal controls (per-entry scale max(1, |u_nom|)).
fn control_distance(u: &[f64], u_nom: &[f64]) -> f64 {
    u.iter()
        .zip(u_nom)
        .map(|(a, b)| ((a - b) / b.abs().max(1.0)).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// One evaluated candidate of a new step.
#[derive(Debug, Clone)]
struct Candidate {
    u: Vec<f64>,
    x_next: Vec<f64>,
    energy: f64,
    target: f64,
    score: f64,
}

/// The candidates of one new step, evaluated and sorted, and the next one to try.
struct Node {
    cands: Vec<Candidate>,
    next: usize,
    /// Why the last candidates were rejected (for the error).
    why: String,
    /// The step's start state when its [`climbing_candidates`] are still to be evaluated.
    climb_from: Option<Vec<f64>>,
}

struct Search<'a, W: Walker + Sync> {
    w: &'a W,
    s: &'a SeedSettings,
    u_nom: Vec<f64>,
    e_nom: f64,
    data: StepData,
    rollouts: usize,
}

impl<W: Walker + Sync> Search<'_, W> {
    fn roll(&mut self, x: &[f64], u: &[f64]) -> Result<Vec<f64>, ModelError> {
        self.rollouts += 1;
        step(self.w, &mut self.data, x, u, None, &self.s.poincare)?;
        Ok(self.data.x_next.clone())
    }

    /// Evaluate every candidate of the step from x (one rollout each); keep the ones that land
    /// on acceptable ground left of the curve of capture, best first. Where the ground rises
    /// ahead ([`climbs`]) the node keeps its climbing candidates for when these run out.
    fn expand(&mut self, x: &[f64]) -> Node {
        let descent = descends(
            self.w.terrain(),
            x[0],
            x[0] + x[1] + self.s.obstacle_range_m,
        );
        let from = x[0] + x[1];
        let climb = self.s.climb
            && climbs(self.w.terrain(), from, from + self.s.obstacle_range_m)
            && !climbing_candidates(self.w.kind(), &self.u_nom).is_empty();
        let list = candidates_for(self.w.kind(), &self.u_nom, descent);
        let (cands, why) = self.evaluate(x, list);
        Node {
            cands,
            next: 0,
            why,
            climb_from: climb.then(|| x.to_vec()),
        }
    }

    /// One rollout of each control in `list` from x; the ones that land on acceptable ground
    /// left of the curve of capture, best first, and why the last others were rejected. With
    /// [`SeedSettings::threads`] > 1 the rollouts run on that many threads, each with its own
    /// [`StepData`]; the verdicts are taken in `list`'s order, as on one thread.
    fn evaluate(&mut self, x: &[f64], list: Vec<Vec<f64>>) -> (Vec<Candidate>, String) {
        self.rollouts += list.len();
        let (w, s, u_nom, e_nom) = (self.w, self.s, self.u_nom.as_slice(), self.e_nom);
        let threads = s.threads.clamp(1, list.len().max(1));
        let verdicts: Vec<Result<Candidate, String>> = if threads == 1 {
            list.into_iter()
                .map(|u| judge(w, s, u_nom, e_nom, &mut self.data, x, u))
                .collect()
        } else {
            let chunk = list.len().div_ceil(threads);
            std::thread::scope(|scope| {
                let workers: Vec<_> = list
                    .chunks(chunk)
                    .map(|part| {
                        scope.spawn(move || {
                            let mut data = StepData::new(w);
                            part.iter()
                                .map(|u| judge(w, s, u_nom, e_nom, &mut data, x, u.clone()))
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                workers
                    .into_iter()
                    .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                    .collect()
            })
        };
        let mut cands = Vec::new();
        let mut why = String::from("no candidate controls");
        for v in verdicts {
            match v {
                Ok(c) => cands.push(c),
                Err(e) => why = e,
            }
        }
        cands.sort_by(|a, b| a.score.total_cmp(&b.score));
        (cands, why)
    }

    /// The first of the [`climbing_candidates`] from x that walks to a foothold clear of edges
    /// and, with `then_nominal`, from which the nominal step walks too.
    fn climbing_step(&mut self, x: &[f64], then_nominal: bool) -> Option<Vec<f64>> {
        let u_nom = self.u_nom.clone();
        for u in climbing_candidates(self.w.kind(), &u_nom) {
            let Ok(v) = self.roll(x, &u) else { continue };
            if foothold_problem(self.w.terrain(), v[0] + v[1], self.s).is_some() {
                continue;
            }
            if !then_nominal || self.roll(&v, &u_nom).is_ok() {
                return Some(v);
            }
        }
        None
    }

    /// The candidate survives `lookahead` nominal steps (a foot lost in a gap ends the lookahead
    /// without rejecting: the search places the feet over gaps itself).
    fn survives(&mut self, x: &[f64]) -> Result<(), String> {
        let mut x = x.to_vec();
        let recovery = if descends(
            self.w.terrain(),
            x[0],
            x[0] + x[1] + self.s.obstacle_range_m,
        ) {
            lookahead_controls(self.w.kind(), &self.u_nom)
        } else {
            Vec::new()
        };
        for k in 0..self.s.lookahead {
            // the nominal step, or else the first recovery step that walks (the CGW's), or
            // where the ground rises ahead the first climbing step that lands clear of edges
            // (the 5-link's); a foot in a gap stays the nominal step's verdict
            let u_nom = self.u_nom.clone();
            let mut result = self.roll(&x, &u_nom);
            let walks = |r: &Result<Vec<f64>, ModelError>| {
                matches!(r, Ok(_) | Err(ModelError::Fell(Fall::FootInGap { .. })))
            };
            for u in &recovery {
                if walks(&result) {
                    break;
                }
                if let Ok(v) = self.roll(&x, u) {
                    result = Ok(v);
                }
            }
            let from = x[0] + x[1];
            if self.s.climb && climbs(self.w.terrain(), from, from + self.s.obstacle_range_m) {
                // a nominal step up that the walker does not walk on from (it falls back off
                // the box one step later) needs the climbing step as much as one that falls
                let falls_after = match &result {
                    Ok(v) if steps_up(self.w.terrain(), v) => self.roll(v, &u_nom).is_err(),
                    _ => false,
                };
                if falls_after || !walks(&result) {
                    if let Some(v) = self.climbing_step(&x, falls_after) {
                        result = Ok(v);
                    }
                }
            }
            match result {
                Ok(v) => x = v,
                // the swing foot dropped near its stance foot: the path, not the landing, is
                // over the gap, and no later choice changes that
                Err(e @ ModelError::Fell(Fall::FootInGap { x: at }))
                    if self.s.swing_margin > 0.0
                        && (at - (x[0] + x[1])).abs() < self.s.swing_margin =>
                {
                    return Err(format!("{k} nominal steps later: {e}"))
                }
                Err(ModelError::Fell(Fall::FootInGap { .. })) => return Ok(()),
                Err(e) => return Err(format!("{k} nominal steps later: {e}")),
            }
        }
        Ok(())
    }
}

/// One candidate control `u` of a new step from x: rolled out through P, kept if it lands on
/// acceptable ground left of the curve of capture (scored against its energy target), else why
/// not.
fn judge<W: Walker>(
    w: &W,
    s: &SeedSettings,
    u_nom: &[f64],
    e_nom: f64,
    data: &mut StepData,
    x: &[f64],
    u: Vec<f64>,
) -> Result<Candidate, String> {
    step(w, data, x, &u, None, &s.poincare)
        .map_err(|e| format!("every candidate failed; the last: {e}"))?;
    let x_next = data.x_next.clone();
    let f = x_next[0] + x_next[1];
    if let Some(p) = foothold_problem(w.terrain(), f, s) {
        return Err(p);
    }
    let (Ok(energy), Ok(margin)) = (local_energy(w, &x_next), capture_margin(w, &x_next, u_nom))
    else {
        return Err(format!("the touchdown at {f:.3} m cannot be rebuilt"));
    };
    if margin < s.capture_margin_j {
        return Err(format!(
            "touchdown at {f:.3} m beyond the curve of capture (margin {margin:.3} J)"
        ));
    }
    let target = energy_target_from(w, Some(x_next[0]), f, e_nom, s);
    let score = (energy - target).abs() + s.control_weight * control_distance(&u, u_nom);
    Ok(Candidate {
        u,
        x_next,
        energy,
        target,
        score,
    })
}

/// Stitch a seed (6.2, Fig 6.1, 6.6): execute `prefix` (the previous plan's remaining controls,
/// may be empty) from `x0`, then choose controls for the remaining steps up to `n_steps` total by
/// the energy method over `w.terrain()` (module docs). Every returned step rolls out through P
/// without a fall; the first `prefix.len()` controls are the prefix, unchanged.
///
/// ```
/// use footfall_model::gait::starting_gait;
/// use footfall_model::poincare::Settings;
/// use footfall_model::ModelKind;
/// use footfall_planner::seed::{seed_horizon, SeedSettings};
///
/// let (w, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
/// let s = SeedSettings::for_gait(&w, &gait);
/// let seed = seed_horizon(&w, &gait.x, &[], 4, &s).unwrap();
/// assert_eq!((seed.u.len(), seed.x.len(), seed.footholds.len()), (4, 5, 4));
/// ```
pub fn seed_horizon<W: Walker + Sync>(
    w: &W,
    x0: &[f64],
    prefix: &[Vec<f64>],
    n_steps: usize,
    s: &SeedSettings,
) -> Result<Seed, SeedError> {
    if n_steps == 0 {
        return Err(SeedError::Input("a seed needs at least one step".into()));
    }
    if prefix.len() > n_steps {
        return Err(SeedError::Input(format!(
            "the prefix has {} steps, more than the {n_steps} asked for",
            prefix.len()
        )));
    }
    if x0.len() != w.nx() || x0.iter().any(|v| !v.is_finite()) {
        return Err(SeedError::Input(format!(
            "x0 must be {} finite section coordinates",
            w.nx()
        )));
    }
    for (k, u) in prefix.iter().enumerate() {
        if u.len() != w.nu() || u.iter().any(|v| !v.is_finite()) {
            return Err(SeedError::Input(format!(
                "prefix control {k} must be {} finite values",
                w.nu()
            )));
        }
    }
    let u_nom = match (&s.nominal_u, prefix.last()) {
        (Some(u), _) => u.clone(),
        (None, Some(u)) => u.clone(),
        (None, None) => w.passive_control(),
    };
    if u_nom.len() != w.nu() || u_nom.iter().any(|v| !v.is_finite()) {
        return Err(SeedError::Input(format!(
            "the nominal controls must be {} finite values",
            w.nu()
        )));
    }
    let mut data = StepData::new(w);
    let mut seed = Seed {
        u: Vec::with_capacity(n_steps),
        x: vec![x0.to_vec()],
        footholds: Vec::with_capacity(n_steps),
        energy: Vec::with_capacity(n_steps),
        phase: Vec::with_capacity(n_steps),
        capture_margin_j: Vec::with_capacity(n_steps),
        capture_energy_j: Vec::with_capacity(n_steps),
        energy_target: Vec::with_capacity(n_steps),
        rollouts: 0,
    };
    // (1) of Fig 6.6: the previously optimized steps, as they were
    let mut x = x0.to_vec();
    for (k, u) in prefix.iter().enumerate() {
        step(w, &mut data, &x, u, None, &s.poincare)
            .map_err(|source| SeedError::PrefixFalls { step: k, source })?;
        x.copy_from_slice(&data.x_next);
        let e = local_energy_of(w, &data.q_end);
        seed.u.push(u.clone());
        seed.x.push(x.clone());
        seed.footholds.push(x[0] + x[1]);
        seed.energy.push(e);
        seed.phase.push(SeedPhase::Prefix);
        seed.energy_target.push(f64::NAN);
    }
    let e_nom = match s.nominal_energy {
        Some(e) if e.is_finite() => e,
        Some(e) => return Err(SeedError::Input(format!("nominal energy {e} J"))),
        None => local_energy(w, &x)?,
    };
    // (2): the new steps, depth first over their candidates
    let mut search = Search {
        w,
        s,
        u_nom,
        e_nom,
        data,
        rollouts: 0,
    };
    let first_new = prefix.len();
    let n_new = n_steps - first_new;
    let mut nodes: Vec<Node> = Vec::with_capacity(n_new);
    let mut chosen: Vec<Candidate> = Vec::with_capacity(n_new);
    let mut states = vec![x];
    while chosen.len() < n_new {
        let k = chosen.len();
        if nodes.len() == k {
            let Some(from) = states.last().cloned() else {
                break;
            };
            let node = search.expand(&from);
            nodes.push(node);
        }
        if search.rollouts > s.max_rollouts {
            return Err(SeedError::Budget {
                rollouts: search.rollouts,
                step: first_new + k,
                reason: nodes[k].why.clone(),
            });
        }
        if s.deadline.is_some_and(|d| std::time::Instant::now() >= d) {
            return Err(SeedError::OutOfTime {
                rollouts: search.rollouts,
                step: first_new + k,
                reason: nodes[k].why.clone(),
            });
        }
        if nodes[k].next == nodes[k].cands.len() {
            if let Some(from) = nodes[k].climb_from.take() {
                // the step's own candidates are spent: now its climbing ones
                let list = climbing_candidates(w.kind(), &search.u_nom);
                let (more, why) = search.evaluate(&from, list);
                if more.is_empty() {
                    nodes[k].why = why;
                }
                nodes[k].cands.extend(more);
                continue;
            }
        }
        let node = &mut nodes[k];
        if node.next < node.cands.len() {
            let cand = node.cands[node.next].clone();
            node.next += 1;
            match search.survives(&cand.x_next) {
                Ok(()) => {
                    states.push(cand.x_next.clone());
                    chosen.push(cand);
                }
                Err(why) => nodes[k].why = why,
            }
            continue;
        }
        // step k has nothing left: back up to step k-1's next candidate
        if k == 0 {
            return Err(SeedError::NoFeasibleStep {
                step: first_new,
                reason: nodes[0].why.clone(),
            });
        }
        let why = nodes.pop().map(|n| n.why).unwrap_or_default();
        chosen.pop();
        states.pop();
        nodes[k - 1].why = format!("step {} had no feasible successor ({why})", first_new + k);
    }
    let mut prev_e = seed
        .energy
        .last()
        .copied()
        .or_else(|| local_energy(w, x0).ok())
        .unwrap_or(e_nom);
    let keep = 1e-3 * e_nom.abs().max(1.0);
    for c in chosen {
        let phase = if c.energy > prev_e + keep {
            SeedPhase::Accumulate
        } else if c.energy < prev_e - keep {
            SeedPhase::Shed
        } else {
            SeedPhase::Keep
        };
        prev_e = c.energy;
        seed.footholds.push(c.x_next[0] + c.x_next[1]);
        seed.energy.push(c.energy);
        seed.phase.push(phase);
        seed.energy_target.push(c.target);
        seed.u.push(c.u);
        seed.x.push(c.x_next);
    }
    // the margin of every touchdown under the control that follows it
    for k in 0..n_steps {
        let u_next = seed.u.get(k + 1).unwrap_or(&search.u_nom);
        let m = capture_margin(w, &seed.x[k + 1], u_next).unwrap_or(f64::NAN);
        seed.capture_margin_j.push(m);
        let e = capture_energy(w, &seed.x[k + 1], u_next).unwrap_or(f64::NAN);
        seed.capture_energy_j.push(e);
    }
    seed.rollouts = search.rollouts;
    Ok(seed)
}
