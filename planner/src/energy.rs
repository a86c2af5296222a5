//! The energy method for the NIP (thesis Ch. 5, App. C): where to step so that a passive
//! inverted pendulum walks on, stops, keeps or changes its energy.
//!
//! A NIP at pre-collision local energy E⁻ (potential from its stance foot) touches down Δx
//! ahead and Δz higher (Δz > 0 up). The pre-impact state is rebuilt from the feet alone (the hip
//! is the upper intersection of the two leg circles, θ̇⁻ < 0 from E⁻) and pushed through the
//! model's own impact map ([`Walker::impact`], angular momentum about the new foot), so
//! E⁺(E⁻, Δx, Δz) is the model's, not a re-derivation. Only walking configurations are used
//! (the hip above both feet, the thesis' -π/2 < θ⁻ < π/2), and steps past the point where the
//! legs open beyond a right angle reverse the walker (θ̇⁺ = cos 2α θ̇⁻ ≥ 0) and count as falls.
//!
//! - [`curve_of_capture`] (5.7), (5.8): the Δx with E⁺ = mgl; shorter walks on, longer falls
//!   back.
//! - [`curve_of_equal_energy`] (5.9), (5.10): the Δx with E⁺ = E⁻; shorter gains, longer loses.
//!
//! Both are the first sign change of E⁺ - target from + to - on a 256-point scan of
//! 0 < Δx < √(4l² - Δz²), refined by bisection to 1e-12 m. In local terms only E/mgl and Δz/l
//! matter: Δx = l F(E/mgl, Δz/l). [`Regression`] is App. C's polynomial (C.1), (C.2).
//!
//! # The thesis' tables C.1 and C.2 (investigation)
//!
//! Numbers from `investigation_of_the_thesis_tables` in `planner/tests/energy.rs` (ignored; run
//! with `--ignored --nocapture`). **Unverified**: that test prints them and asserts nothing, and
//! CI does not run it; what CI checks is `thesis_tables_match_the_exact_curves_only_transposed`
//! (at mgl = 10 J, l = 1 m only: the transposed tables fit the exact curves, the printed ones do
//! not, C.1 as printed falls with energy). The scans over mgl and l, "for any mgl or l" and the
//! best fit at (10.1 J, 1.01 m) are the investigation's, unverified. "±1σ rms" is the RMS of |table - exact| on a 21 × 21 grid over
//! μ ± 1σ; [`table_error`] is the max over μ ± 1.5σ (41 × 41 unless noted), grid points without
//! an exact root skipped.
//!
//! **As printed (rows = powers of Δz\*, as the thesis labels them and `appendix-c.toml`
//! transcribes them), the tables are not the NIP's curves for any mgl or l.** At mgl = 10 J,
//! l = 1 m: C.1 table_error 28.3 m (1316 points), ±1σ max 5.93 m, rms 0.914 m; C.2 table_error
//! 1.89 m (1365 points), ±1σ max 0.81 m, rms 0.286 m. Scanning mgl ∈ [5, 30] J (l = 1 m, step
//! 0.5) and l ∈ [0.3, 2] m (mgl = 10 J, step 0.05), among parameter sets with ≥ 80 % of the ±1σ
//! grid having a root: C.1's best ±1σ rms is 0.875 m (mgl 7 J) and its table_error never drops
//! below 27.9 m (n = 21); C.2's best ±1σ rms is 0.242 m (l 0.7 m), best table_error 1.28 m. The
//! decisive sign: C.1 as printed *falls* with energy at its mean point (∂Δx/∂E = c₀₁/σ_E =
//! -0.022 m/J, and along Δz = μ_Δz it falls monotonically from 1.18 m at E = 8.5 J to -1.54 m at
//! 20.6 J), while every NIP's curve of capture rises with energy (∂E⁺/∂E⁻ = cos²2α > 0 and E⁺
//! falls with Δx at the root; exact at the mean point, mgl 10 J, l 1 m: +0.032 m/J) — as the
//! thesis itself says ("as energy increases, the biped can step higher and further").
//!
//! **Read transposed (row n = power of E\*, entry m = power of Δz\*; [`Regression::transposed`]),
//! both tables are the exact curves at mgl = 10 J, l = 1 m**, the parameters of Fig 5.6 and 7.4:
//!
//! | | table_error (n = 41) | ±1σ max | ±1σ rms | at μ: table / exact |
//! |---|---|---|---|---|
//! | C.1ᵀ, capture | 0.230 m (1316 pts) | 0.113 m | 0.0415 m | 1.0236 / 0.9940 m |
//! | C.2ᵀ, equal energy | 0.564 m (1365 pts) | 0.070 m | 0.0162 m | 0.4126 / 0.4212 m |
//!
//! The 1-D scans have their sharp minimum there (C.1ᵀ ±1σ rms 0.108 / 0.116 m at mgl 9.5 / 11 J,
//! 0.119 / 0.071 m at l 0.9 / 1.05 m; C.2ᵀ 0.121 / 0.137 m at mgl 8.5 / 11.5 J, 0.026 / 0.055 m at
//! l 0.95 / 1.1 m), and a 2-D search over mgl ∈ [9, 11] J × l ∈ [0.9, 1.1] m (steps 0.1 J,
//! 0.01 m, 15 × 15 grid) lands on (10.1 J, 1.01 m), rms 0.0381 m vs 0.0403 m at (10, 1), for
//! C.1ᵀ, and (10.0 J, 0.99 m), 0.0164 vs 0.0173 m, for C.2ᵀ: (10 J, 1 m) within the resolution the
//! regressions allow. The mean point alone does not discriminate (at μ the exact C.1 Δx is
//! 1.172 / 1.092 / 0.994 / 0.827 m for mgl 5 / 7.5 / 10 / 12.5 J, and 0.484 / 0.790 / 1.198 /
//! 2.011 m for l 0.5 / 0.8 / 1.2 / 2 m; C.2: 0.104 / 0.282 / 0.421 / 0.574 m and 0.146 / 0.341 /
//! 0.489 / 0.697 m), the shape does. The remaining error is the regressions': the large
//! table_error values sit in corners of the μ ± 1.5σ box the thesis evidently did not sample
//! (C.1ᵀ at E = 8.5 J < mgl, Δz = -0.36 m; C.2ᵀ at E = 7.3 J, Δz ≈ 0, where the polynomial
//! extrapolates), and C.1ᵀ goes strongly negative exactly where no capture step exists (low E,
//! high Δz). The gradients at μ are the polynomials' too (C.1ᵀ (∂/∂E, ∂/∂Δz) = (-0.002 m/J,
//! -0.305) vs exact (+0.032, -0.847); C.2ᵀ (-0.034, -0.314) vs (-0.031, -0.223)). Table C.3
//! (compass gait) is parsed but not checked here; it may share the transposition.
//!
//! Our own fits ([`Regression::fit`] on 41 × 41 exact samples, mgl 10 J, l 1 m): order 6 for the
//! curve of capture over C.1's μ ± 1.5σ: max 0.126 m (at E 9.4 J, Δz -0.06 m, Δx 0.47 m, where the
//! curve steepens towards its end), 99th percentile 0.032 m, rms 0.0104 m, 0.258 m max on a
//! staggered grid (C.1ᵀ on the same samples: max 0.230 m); over μ ± 1σ: max 0.152 m, p99 0.023 m,
//! rms 0.0074 m. Order 4 for the curve of equal energy over C.2's μ ± 1.5σ: max 0.142 m, p99
//! 0.062 m, rms 0.0153 m (C.2ᵀ: 0.564 m); over μ ± 1σ: max 0.041 m, p99 0.011 m, rms 0.0038 m
//! (C.2ᵀ: 0.070 m). So the tables, transposed, are as good as such polynomials get near their
//! means and no better at the edges; for planning, use the exact curves.

use footfall_model::models::{direction_angle, hip_from_feet, FullState, InvertedPendulum, Walker};
use nalgebra::{DMatrix, DVector};

/// What can go wrong when computing the energy curves or their regressions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnergyError {
    #[error("{what} is not finite")]
    NonFinite { what: &'static str },
    #[error("the walker's parameters are not usable (m = {mass} kg, l = {leg} m)")]
    BadWalker { mass: f64, leg: f64 },
    #[error("a step of {dx} m is not forward")]
    NotForward { dx: f64 },
    #[error("feet {dx} m apart and {dz} m higher are out of two legs' reach")]
    OutOfReach { dx: f64, dz: f64 },
    #[error("with feet {dx} m apart and {dz} m higher the hip is not above both feet")]
    HipBelowFoot { dx: f64, dz: f64 },
    #[error(
        "a walker with E⁻ = {e_minus} J never reaches the pre-impact configuration \
         (its potential there is {potential} J)"
    )]
    Unreachable { e_minus: f64, potential: f64 },
    #[error("no {curve} for E⁻ = {e_minus} J, Δz = {dz} m with 0 < Δx < {dx_max} m")]
    NoRoot {
        curve: Curve,
        e_minus: f64,
        dz: f64,
        dx_max: f64,
    },
    #[error("no walk-on / fall-back decision at Δx = {dx} m inside the capture bracket")]
    NoDecision { dx: f64 },
    #[error("regression: {0}")]
    Regression(String),
    /// A walk planned with the curves went wrong on the model (gap crossing).
    #[error("walk: {0}")]
    Walk(String),
    /// The model refused a state or a step the curves asked of it.
    #[error(transparent)]
    Model(#[from] footfall_model::ModelError),
}

/// The two curves of Ch. 5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Curve {
    /// E⁺ = mgl (5.7), (5.8): the walker comes to rest upright.
    Capture,
    /// E⁺ = E⁻ (5.9), (5.10): the step keeps its local energy.
    EqualEnergy,
}

impl std::fmt::Display for Curve {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Curve::Capture => "curve of capture",
            Curve::EqualEnergy => "curve of equal energy",
        })
    }
}

fn finite(v: f64, what: &'static str) -> Result<(), EnergyError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EnergyError::NonFinite { what })
    }
}

fn check_walker(nip: &InvertedPendulum) -> Result<(), EnergyError> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if ok(nip.mass) && ok(nip.leg) {
        Ok(())
    } else {
        Err(EnergyError::BadWalker {
            mass: nip.mass,
            leg: nip.leg,
        })
    }
}

/// The pre-impact state of a NIP with local energy `e_minus` (from its stance foot at the
/// origin) whose swing foot touches down `dx` ahead and `dz` higher: both feet a leg length from
/// the hip, the hip the upper intersection of the two circles, moving forward (θ̇⁻ < 0).
pub fn pre_impact_state(
    nip: &InvertedPendulum,
    e_minus: f64,
    dx: f64,
    dz: f64,
) -> Result<FullState<f64>, EnergyError> {
    check_walker(nip)?;
    finite(e_minus, "E⁻")?;
    finite(dx, "Δx")?;
    finite(dz, "Δz")?;
    if dx <= 0.0 {
        return Err(EnergyError::NotForward { dx });
    }
    let l = nip.leg;
    let foot = [dx, dz];
    let hip = hip_from_feet([0.0, 0.0], l, foot, l).ok_or(EnergyError::OutOfReach { dx, dz })?;
    // walking configurations only (the thesis' -π/2 < θ⁻ < π/2): the hip above both feet
    if hip[1] <= 0.0 || hip[1] <= dz {
        return Err(EnergyError::HipBelowFoot { dx, dz });
    }
    let phi1 = direction_angle(hip);
    let phi2 = direction_angle([foot[0] - hip[0], foot[1] - hip[1]]);
    let potential = nip.mgl() * phi1.cos();
    let kinetic = e_minus - potential;
    if kinetic < 0.0 {
        return Err(EnergyError::Unreachable { e_minus, potential });
    }
    let rate = -(2.0 * kinetic / (nip.mass * l * l)).sqrt();
    let mut q = FullState::<f64>::zeros(2);
    q.phi[0] = phi1;
    // the swing leg's absolute angle, unwrapped next to the stance leg's as the model keeps it
    q.phi[1] = phi1 + footfall_model::ad::wrap(phi2 - phi1);
    q.dphi[0] = rate;
    q.dphi[1] = rate;
    Ok(q)
}

/// The post-impact state (local to the new stance foot) from the model's own impact map.
pub fn post_impact_state(
    nip: &InvertedPendulum,
    e_minus: f64,
    dx: f64,
    dz: f64,
) -> Result<FullState<f64>, EnergyError> {
    let q = pre_impact_state(nip, e_minus, dx, dz)?;
    let mut out = FullState::<f64>::zeros(2);
    Walker::impact(nip, &q, &[dx], &mut out);
    Ok(out)
}

/// E⁺: the local energy after stepping `dx` ahead and `dz` up at pre-impact local energy
/// `e_minus`, measured from the new stance foot.
pub fn post_impact_energy(
    nip: &InvertedPendulum,
    e_minus: f64,
    dx: f64,
    dz: f64,
) -> Result<f64, EnergyError> {
    let q = post_impact_state(nip, e_minus, dx, dz)?;
    Ok(nip.local_energy(&q))
}

/// Grid points of the bracketing scan over 0 < Δx < Δx_max.
const SCAN: usize = 256;
/// Root tolerance in Δx, m.
const DX_TOL: f64 = 1e-12;

/// The Δx in (0, Δx_max) where `E⁺(Δx) - target(...)` changes sign from + (short step, walking
/// on / gaining) to - (long step, falling back / losing): the first such crossing of a scan,
/// refined by bisection to [`DX_TOL`]. Points the walker cannot reach break brackets.
fn root(nip: &InvertedPendulum, e_minus: f64, dz: f64, curve: Curve) -> Result<f64, EnergyError> {
    check_walker(nip)?;
    finite(e_minus, "E⁻")?;
    finite(dz, "Δz")?;
    let l = nip.leg;
    let target = match curve {
        Curve::Capture => nip.mgl(),
        Curve::EqualEnergy => e_minus,
    };
    let span = 4.0 * l * l - dz * dz;
    let dx_max = if span > 0.0 { span.sqrt() } else { 0.0 };
    let no_root = EnergyError::NoRoot {
        curve,
        e_minus,
        dz,
        dx_max,
    };
    if dx_max <= 0.0 {
        return Err(no_root);
    }
    // E⁺ - target, or None where the walker cannot reach the configuration. Past the step where
    // the legs open to a right angle (cos 2α ≤ 0) the impact reverses the walker (θ̇⁺ ≥ 0): it
    // falls back whatever its energy, so the scan ends there.
    let f = |dx: f64| -> Result<Option<f64>, EnergyError> {
        let q = post_impact_state(nip, e_minus, dx, dz)?;
        Ok((q.dphi[0] < 0.0).then(|| nip.local_energy(&q) - target))
    };
    let mut prev: Option<(f64, f64)> = None;
    for i in 0..SCAN {
        let b = dx_max * (i as f64 + 0.5) / SCAN as f64;
        let fb = match f(b) {
            Ok(Some(v)) => v,
            Ok(None) => break,
            Err(_) => {
                prev = None;
                continue;
            }
        };
        if fb == 0.0 {
            return Ok(b);
        }
        if let Some((mut a, fa)) = prev {
            if fa > 0.0 && fb < 0.0 {
                let mut hi = b;
                while hi - a > DX_TOL {
                    let mid = 0.5 * (a + hi);
                    if mid <= a || mid >= hi {
                        break;
                    }
                    match f(mid) {
                        Ok(Some(0.0)) => return Ok(mid),
                        Ok(Some(v)) if v > 0.0 => a = mid,
                        Ok(Some(_)) => hi = mid,
                        // neither a reversal nor an unreachable point can lie between two
                        // regular ones; should one, report no root rather than guess
                        _ => return Err(no_root),
                    }
                }
                return Ok(0.5 * (a + hi));
            }
        }
        prev = Some((b, fb));
    }
    Err(no_root)
}

/// The curve of capture (5.7), (5.8): the step Δx at which the walker, at pre-impact local
/// energy `e_minus`, stepping `dz` up, comes to rest at the upright equilibrium (E⁺ = mgl).
/// Shorter steps walk on, longer ones fall back.
pub fn curve_of_capture(nip: &InvertedPendulum, e_minus: f64, dz: f64) -> Result<f64, EnergyError> {
    root(nip, e_minus, dz, Curve::Capture)
}

/// The curve of equal energy (5.9), (5.10): the step Δx with E⁺ = E⁻. Shorter steps gain local
/// energy, longer ones lose it.
pub fn curve_of_equal_energy(
    nip: &InvertedPendulum,
    e_minus: f64,
    dz: f64,
) -> Result<f64, EnergyError> {
    root(nip, e_minus, dz, Curve::EqualEnergy)
}

/// Either curve.
pub fn curve(
    nip: &InvertedPendulum,
    curve: Curve,
    e_minus: f64,
    dz: f64,
) -> Result<f64, EnergyError> {
    root(nip, e_minus, dz, curve)
}

/// App. C regression: Δx = Σ_{m+n ≤ O} c[n][m] E*^m Δz*^n with E* = (E-μ_E)/σ_E,
/// Δz* = (Δz-μ_Δz)/σ_Δz (C.1), (C.2). Row n of `c` is the power of Δz*, entry m of a row the
/// power of E*; row n has `order + 1 - n` entries.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Regression {
    pub order: usize,
    pub mu_e: f64,
    pub sigma_e: f64,
    pub mu_dz: f64,
    pub sigma_dz: f64,
    pub c: Vec<Vec<f64>>,
}

/// The tables of App. C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ThesisTable {
    /// Table C.1: NIP curve of capture, order 6.
    C1NipCapture,
    /// Table C.2: NIP curve of equal energy, order 4.
    C2NipEqualEnergy,
    /// Table C.3: compass gait walker curve of capture (in E_[n-1]), order 5.
    C3CgwCapture,
}

impl ThesisTable {
    /// The table's key in `planner/data/appendix-c.toml`.
    pub fn key(self) -> &'static str {
        match self {
            ThesisTable::C1NipCapture => "c1_nip_curve_of_capture",
            ThesisTable::C2NipEqualEnergy => "c2_nip_curve_of_equal_energy",
            ThesisTable::C3CgwCapture => "c3_cgw_curve_of_capture",
        }
    }

    /// The NIP curve the table regresses (C.3 is the compass gait walker's).
    pub fn nip_curve(self) -> Option<Curve> {
        match self {
            ThesisTable::C1NipCapture => Some(Curve::Capture),
            ThesisTable::C2NipEqualEnergy => Some(Curve::EqualEnergy),
            ThesisTable::C3CgwCapture => None,
        }
    }
}

const APPENDIX_C: &str = include_str!("../data/appendix-c.toml");

#[derive(serde::Deserialize)]
struct RawTable {
    mu_e: f64,
    sigma_e: f64,
    mu_dz: f64,
    sigma_dz: f64,
    c: Vec<Vec<f64>>,
}

impl Regression {
    fn monomials(order: usize, es: f64, zs: f64, out: &mut Vec<f64>) {
        out.clear();
        let mut zn = 1.0;
        for n in 0..=order {
            let mut em = 1.0;
            for _ in 0..=order - n {
                out.push(em * zn);
                em *= es;
            }
            zn *= zs;
        }
    }

    /// Δx at (E, Δz).
    pub fn eval(&self, e: f64, dz: f64) -> f64 {
        let es = (e - self.mu_e) / self.sigma_e;
        let zs = (dz - self.mu_dz) / self.sigma_dz;
        let mut sum = 0.0;
        let mut zn = 1.0;
        for row in &self.c {
            let mut em = 1.0;
            for &c in row {
                sum += c * em * zn;
                em *= es;
            }
            zn *= zs;
        }
        sum
    }

    /// Least squares over samples (E, Δz, Δx) with inputs normalized by their sample mean and
    /// (population) standard deviation, all monomials of total degree ≤ `order` (the tables'
    /// triangular layout), solved by SVD.
    pub fn fit(samples: &[[f64; 3]], order: usize) -> Result<Regression, EnergyError> {
        let terms = (order + 1) * (order + 2) / 2;
        if samples.len() < terms {
            return Err(EnergyError::Regression(format!(
                "{} samples for {terms} coefficients of order {order}",
                samples.len()
            )));
        }
        if samples.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EnergyError::NonFinite { what: "a sample" });
        }
        let n = samples.len() as f64;
        let stats = |k: usize| {
            let mu = samples.iter().map(|s| s[k]).sum::<f64>() / n;
            let var = samples.iter().map(|s| (s[k] - mu).powi(2)).sum::<f64>() / n;
            (mu, var.sqrt())
        };
        let (mu_e, sigma_e) = stats(0);
        let (mu_dz, sigma_dz) = stats(1);
        let flat = |mu: f64, sigma: f64| sigma <= 1e-12 * mu.abs().max(1e-3);
        if flat(mu_e, sigma_e) || flat(mu_dz, sigma_dz) {
            return Err(EnergyError::Regression(
                "the samples do not vary in both inputs".into(),
            ));
        }
        let mut a = DMatrix::<f64>::zeros(samples.len(), terms);
        let mut b = DVector::<f64>::zeros(samples.len());
        let mut row = Vec::with_capacity(terms);
        for (i, s) in samples.iter().enumerate() {
            Self::monomials(
                order,
                (s[0] - mu_e) / sigma_e,
                (s[1] - mu_dz) / sigma_dz,
                &mut row,
            );
            for (j, v) in row.iter().enumerate() {
                a[(i, j)] = *v;
            }
            b[i] = s[2];
        }
        let svd = a.clone().svd(true, true);
        let eps = svd.singular_values.max() * 1e-13;
        let solve = |rhs: &DVector<f64>| {
            svd.solve(rhs, eps)
                .map_err(|e| EnergyError::Regression(e.to_string()))
        };
        let mut x = solve(&b)?;
        // nalgebra's SVD reconstructs A only to ~1e-9 relative; a few steps of iterative
        // refinement with the same factors bring the solution to working precision
        for _ in 0..4 {
            let r = &b - &a * &x;
            x += solve(&r)?;
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EnergyError::Regression(
                "the least-squares solve failed".into(),
            ));
        }
        let mut c = Vec::with_capacity(order + 1);
        let mut k = 0;
        for n in 0..=order {
            c.push(x.as_slice()[k..k + order + 1 - n].to_vec());
            k += order + 1 - n;
        }
        Ok(Regression {
            order,
            mu_e,
            sigma_e,
            mu_dz,
            sigma_dz,
            c,
        })
    }

    /// Tables C.1, C.2, C.3 as transcribed in `planner/data/appendix-c.toml` (embedded).
    pub fn thesis_table(name: ThesisTable) -> Regression {
        let mut tables: std::collections::BTreeMap<String, RawTable> =
            toml::from_str(APPENDIX_C).expect("planner/data/appendix-c.toml is valid");
        let raw = tables
            .remove(name.key())
            .expect("planner/data/appendix-c.toml holds all three tables");
        Regression {
            order: raw.c.len().saturating_sub(1),
            mu_e: raw.mu_e,
            sigma_e: raw.sigma_e,
            mu_dz: raw.mu_dz,
            sigma_dz: raw.sigma_dz,
            c: raw.c,
        }
    }

    /// The same polynomial with the roles of the two powers swapped: c'[n][m] = c[m][n] (row n
    /// the power of E*, entry m the power of Δz*). The thesis' tables C.1 and C.2 only match the
    /// NIP's curves read this way (see the module notes).
    pub fn transposed(&self) -> Regression {
        let rows = self.c.len();
        let c = (0..rows)
            .map(|n| {
                (0..rows)
                    .map_while(|m| self.c.get(m).and_then(|row| row.get(n)).copied())
                    .collect()
            })
            .collect();
        Regression { c, ..self.clone() }
    }

    /// The table's own domain, μ ± `k`σ in each input: ((E_lo, E_hi), (Δz_lo, Δz_hi)).
    pub fn domain(&self, k: f64) -> ((f64, f64), (f64, f64)) {
        (
            (self.mu_e - k * self.sigma_e, self.mu_e + k * self.sigma_e),
            (
                self.mu_dz - k * self.sigma_dz,
                self.mu_dz + k * self.sigma_dz,
            ),
        )
    }
}

fn grid(range: (f64, f64), n: usize, i: usize) -> f64 {
    if n <= 1 {
        0.5 * (range.0 + range.1)
    } else {
        range.0 + (range.1 - range.0) * i as f64 / (n - 1) as f64
    }
}

/// Sample a curve on an `n_e` × `n_dz` grid of (E, Δz) (endpoints included), skipping points
/// with no root; `progress(done, total)` is called after each grid point. Returns (E, Δz, Δx).
pub fn sample_curve(
    nip: &InvertedPendulum,
    curve: Curve,
    e_range: (f64, f64),
    dz_range: (f64, f64),
    n_e: usize,
    n_dz: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<[f64; 3]> {
    let total = n_e * n_dz;
    let mut out = Vec::with_capacity(total);
    for i in 0..n_e {
        let e = grid(e_range, n_e, i);
        for j in 0..n_dz {
            let dz = grid(dz_range, n_dz, j);
            if let Ok(dx) = root(nip, e, dz, curve) {
                out.push([e, dz, dx]);
            }
            progress(i * n_dz + j + 1, total);
        }
    }
    out
}

/// Max |table(E, Δz) - exact(E, Δz)| over the table's own domain (μ ± 1.5σ in each input, an
/// `n` × `n` grid), skipping points with no exact root, and how many points were compared
/// (the max is NaN when none were).
pub fn table_error(
    nip: &InvertedPendulum,
    table: &Regression,
    curve: Curve,
    n: usize,
) -> (f64, usize) {
    let (e_range, dz_range) = table.domain(1.5);
    let samples = sample_curve(nip, curve, e_range, dz_range, n, n, &mut |_, _| {});
    let err = samples
        .iter()
        .map(|s| (table.eval(s[0], s[1]) - s[2]).abs())
        .fold(f64::NAN, f64::max);
    (err, samples.len())
}
