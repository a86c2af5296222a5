//! An adaptive Dormand–Prince 5(4) integrator with dense output and event location.
//!
//! The swing phase (3.5) is integrated from the post-impact state until the guard φ (4.8)
//! crosses zero. Forward sensitivities (B.10), (B.11) ride along in the same state vector; the
//! step size is controlled on the physical state only (the first `n_err` components), so a
//! rollout with sensitivities takes exactly the steps of a plain rollout and its sensitivities are
//! the derivatives of the very steps taken.
//!
//! An event is located in two stages: the root of the guard on the 4th-order dense output of the
//! step brackets it, then Newton iterations on exact Runge–Kutta steps from the start of the step
//! (not on the interpolant) move it until the time changes by less than 1e-13 s, so the final
//! state satisfies φ = 0 to rounding and its sensitivities are those of the step actually taken.
//!
//! Two drivers share the stepper, its dense output and the event location:
//! - [`Dopri::integrate`] runs one swing from its start to the touchdown (the Poincaré map);
//! - [`Stepper::advance`] / [`Stepper::advance_to`] are stateful: they advance the state to one
//!   time after another and keep the step size between calls, stopping early at the first
//!   counted guard crossing. The simulated robot uses them to integrate one control tick at a
//!   time under a held force.
//!
//! [`Dopri`] and [`Stepper`] hold all buffers; after the first call they allocate nothing.

use crate::Fall;

/// The right-hand side, guard and fall checks of one swing phase.
pub trait OdeSystem {
    /// Length of the integrated vector.
    fn dim(&self) -> usize;
    /// Number of leading components that step-size control looks at.
    fn n_err(&self) -> usize;
    /// dz/dt at (t, z).
    fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]);
    /// The guard φ on the physical state `y = z[..n_err]`; a touchdown is a crossing from
    /// positive to non-positive.
    fn guard(&mut self, t: f64, y: &[f64]) -> f64;
    /// dφ/dt along the flow, with `dy` the time derivative of `y`.
    fn guard_rate(&mut self, t: f64, y: &[f64], dy: &[f64]) -> f64;
    /// Whether a crossing at this state is a touchdown (and not a scuff).
    fn counts(&mut self, t: f64, y: &[f64]) -> bool;
    /// A fall at this state, if any.
    fn fall(&mut self, t: f64, y: &[f64]) -> Option<Fall>;
    /// Called with every accepted point, including the initial point and the touchdown.
    fn observe(&mut self, _t: f64, _z: &[f64]) {}
}

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tolerances {
    /// Relative tolerance of the error estimate.
    pub rtol: f64,
    /// Absolute tolerance of the error estimate.
    pub atol: f64,
    /// Largest step, s (also bounds how long a scuff can hide inside one step).
    pub h_max: f64,
    /// First trial step, s.
    pub h_init: f64,
    /// No touchdown within this time is a fall, s.
    pub t_max: f64,
    /// Limit on the number of integrator steps.
    pub max_steps: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-9,
            atol: 1e-11,
            h_max: 0.02,
            h_init: 1e-3,
            t_max: 5.0,
            max_steps: 100_000,
        }
    }
}

impl Tolerances {
    /// Same settings at another relative tolerance (absolute tolerance scaled along).
    pub fn with_rtol(self, rtol: f64) -> Self {
        Tolerances {
            rtol,
            atol: rtol * 1e-2,
            ..self
        }
    }
}

/// How an integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ending {
    /// Touchdown at this time; the integrator's state is the state at touchdown.
    Touchdown {
        t: f64,
    },
    Fell(Fall),
}

/// Why an integration could not go on (a bug in the system or its settings, not a fall).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    #[error("more than {0} steps without touchdown")]
    TooManySteps(usize),
    #[error("non-finite state")]
    NonFinite,
    #[error("step size underflow at t = {t} s")]
    StepUnderflow { t: f64 },
}

/// Statistics of the last integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evals: usize,
}

/// The Dormand–Prince 5(4) tableau: stage times c, stage weights a (the last row a7 is the
/// 5th-order solution), error weights e and the dense-output weights d.
pub mod tableau {
    pub const C2: f64 = 1.0 / 5.0;
    pub const C3: f64 = 3.0 / 10.0;
    pub const C4: f64 = 4.0 / 5.0;
    pub const C5: f64 = 8.0 / 9.0;
    pub const A21: f64 = 1.0 / 5.0;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    pub const A71: f64 = 35.0 / 384.0;
    pub const A73: f64 = 500.0 / 1113.0;
    pub const A74: f64 = 125.0 / 192.0;
    pub const A75: f64 = -2187.0 / 6784.0;
    pub const A76: f64 = 11.0 / 84.0;
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
    pub const D1: f64 = -12715105075.0 / 11282082432.0;
    pub const D3: f64 = 87487479700.0 / 32700410799.0;
    pub const D4: f64 = -10690763975.0 / 1880347072.0;
    pub const D5: f64 = 701980252875.0 / 199316789632.0;
    pub const D6: f64 = -1453857185.0 / 822651844.0;
    pub const D7: f64 = 69997945.0 / 29380423.0;
}

use tableau::*;

/// Dormand–Prince 5(4) scratch and driver.
#[derive(Debug, Clone, Default)]
pub struct Dopri {
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    y_new: Vec<f64>,
    y_start: Vec<f64>,
    dense: Vec<f64>,
    stats: Stats,
}

impl Dopri {
    /// Buffers for vectors of length `dim`.
    pub fn new(dim: usize) -> Self {
        let mut d = Dopri::default();
        d.resize(dim);
        d
    }

    fn resize(&mut self, dim: usize) {
        if self.tmp.len() != dim {
            for k in &mut self.k {
                k.resize(dim, 0.0);
            }
            self.tmp.resize(dim, 0.0);
            self.y_new.resize(dim, 0.0);
            self.y_start.resize(dim, 0.0);
            self.dense.resize(dim, 0.0);
        }
    }

    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// dz/dt at the end of the last step (at touchdown after an event).
    pub fn last_derivative(&self) -> &[f64] {
        &self.k[6]
    }

    /// One Dormand–Prince step of size `h` from (t, y0) with k[0] = f(t, y0) already set.
    /// Writes the 5th-order solution to `y_new` and k[1..7] (k[6] = f at the new point).
    /// Returns the scaled error norm over the first `n_err` components.
    fn step<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        y0: &[f64],
        h: f64,
        tol: &Tolerances,
    ) -> f64 {
        let n = y0.len();
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let tmp = &mut self.tmp[..n];
        // Every slice is cut to n so that the stage loops run without bounds checks (and
        // vectorize); the arithmetic is the same expression in the same order.
        let y0 = &y0[..n];
        {
            let k1 = &k1[..n];
            for i in 0..n {
                tmp[i] = y0[i] + h * A21 * k1[i];
            }
        }
        sys.rhs(t + C2 * h, tmp, k2);
        {
            let (k1, k2) = (&k1[..n], &k2[..n]);
            for i in 0..n {
                tmp[i] = y0[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
        }
        sys.rhs(t + C3 * h, tmp, k3);
        {
            let (k1, k2, k3) = (&k1[..n], &k2[..n], &k3[..n]);
            for i in 0..n {
                tmp[i] = y0[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
        }
        sys.rhs(t + C4 * h, tmp, k4);
        {
            let (k1, k2, k3, k4) = (&k1[..n], &k2[..n], &k3[..n], &k4[..n]);
            for i in 0..n {
                tmp[i] = y0[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
        }
        sys.rhs(t + C5 * h, tmp, k5);
        {
            let (k1, k2, k3, k4, k5) = (&k1[..n], &k2[..n], &k3[..n], &k4[..n], &k5[..n]);
            for i in 0..n {
                tmp[i] = y0[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
        }
        sys.rhs(t + h, tmp, k6);
        let y_new = &mut self.y_new[..n];
        {
            let (k1, k3, k4, k5, k6) = (&k1[..n], &k3[..n], &k4[..n], &k5[..n], &k6[..n]);
            for i in 0..n {
                y_new[i] = y0[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
        }
        sys.rhs(t + h, y_new, k7);
        self.stats.rhs_evals += 6;
        let ne = sys.n_err();
        let mut err = 0.0;
        for i in 0..ne {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = tol.atol + tol.rtol * y0[i].abs().max(y_new[i].abs());
            err += (e / sc) * (e / sc);
        }
        (err / ne as f64).sqrt()
    }

    /// Dense output of the first `n` components at t0 + θ h of the last step (y0 = y_start).
    fn interpolate(&mut self, h: f64, theta: f64, n: usize) {
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        for i in 0..n {
            let y0 = self.y_start[i];
            let r2 = self.y_new[i] - y0;
            let r3 = h * k1[i] - r2;
            let r4 = r2 - h * k7[i] - r3;
            let r5 =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            let th1 = 1.0 - theta;
            self.dense[i] = y0 + theta * (r2 + th1 * (r3 + theta * (r4 + th1 * r5)));
        }
    }

    /// Integrate `z` (in place) from `t0` until a counted touchdown or a fall.
    pub fn integrate<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t0: f64,
        z: &mut [f64],
        tol: &Tolerances,
    ) -> Result<Ending, IntegrateError> {
        let n = sys.dim();
        assert_eq!(z.len(), n, "integrate: state length");
        self.resize(n);
        self.stats = Stats::default();
        let ne = sys.n_err();
        let mut t = t0;
        let mut h = tol.h_init.min(tol.h_max);
        sys.rhs(t, z, &mut self.k[0]);
        self.stats.rhs_evals += 1;
        let mut g_prev = sys.guard(t, &z[..ne]);
        sys.observe(t, z);
        let mut last_rejected = false;
        loop {
            if self.stats.accepted + self.stats.rejected >= tol.max_steps {
                return Err(IntegrateError::TooManySteps(tol.max_steps));
            }
            if t - t0 >= tol.t_max {
                return Ok(Ending::Fell(Fall::NoTouchdown { t_max: tol.t_max }));
            }
            h = h.min(tol.h_max);
            self.y_start.copy_from_slice(z);
            let y0 = std::mem::take(&mut self.y_start);
            let err = self.step(sys, t, &y0, h, tol);
            self.y_start = y0;
            if !err.is_finite() {
                if h < 1e-14 {
                    return Err(IntegrateError::NonFinite);
                }
                h *= reject_factor(err);
                self.stats.rejected += 1;
                continue;
            }
            if err > 1.0 {
                self.stats.rejected += 1;
                h *= reject_factor(err);
                last_rejected = true;
                if h < 1e-14 {
                    return Err(IntegrateError::StepUnderflow { t });
                }
                continue;
            }
            self.stats.accepted += 1;
            let g_new = sys.guard(t + h, &self.y_new[..ne]);
            if g_prev > 0.0 && g_new <= 0.0 {
                if let Some(t_e) = self.locate(sys, t, h, g_prev, g_new) {
                    // Refine on exact RK steps from the start of this step.
                    let t_c = self.refine(sys, t, t_e, z, tol);
                    sys.observe(t_c, z);
                    return Ok(Ending::Touchdown { t: t_c });
                }
            }
            t += h;
            z.copy_from_slice(&self.y_new);
            self.k.swap(0, 6);
            g_prev = g_new;
            sys.observe(t, z);
            if let Some(f) = sys.fall(t, &z[..ne]) {
                return Ok(Ending::Fell(f));
            }
            let mut fac = accept_factor(err);
            if last_rejected {
                fac = fac.min(1.0);
            }
            last_rejected = false;
            h *= fac;
        }
    }

    /// Root of the guard on the dense output of the step [t, t + h]; `None` if the crossing
    /// does not count (a scuff).
    fn locate<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        g0: f64,
        g1: f64,
    ) -> Option<f64> {
        let ne = sys.n_err();
        // Illinois (modified regula falsi) on θ ∈ [0, 1].
        let (mut a, mut b, mut ga, mut gb) = (0.0, 1.0, g0, g1);
        let mut side = 0;
        let mut theta = 1.0;
        for _ in 0..100 {
            theta = (a * gb - b * ga) / (gb - ga);
            if !(theta > a && theta < b) {
                theta = 0.5 * (a + b);
            }
            self.interpolate(h, theta, ne);
            let dense = std::mem::take(&mut self.dense);
            let g = sys.guard(t + theta * h, &dense[..ne]);
            self.dense = dense;
            if g > 0.0 {
                a = theta;
                ga = g;
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            } else {
                b = theta;
                gb = g;
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            }
            if (b - a) * h < 1e-15 || g == 0.0 {
                break;
            }
        }
        self.interpolate(h, theta, ne);
        let dense = std::mem::take(&mut self.dense);
        let counts = sys.counts(t + theta * h, &dense[..ne]);
        self.dense = dense;
        counts.then_some(t + theta * h)
    }

    /// Newton on exact RK steps from (t, z) to the guard's root near `t_e`. Leaves the state at
    /// touchdown in `z` and returns the touchdown time.
    fn refine<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        mut t_e: f64,
        z: &mut [f64],
        tol: &Tolerances,
    ) -> f64 {
        let ne = sys.n_err();
        // `z` still holds the state at the start of the step and k[0] its derivative.
        let mut best = (f64::INFINITY, t_e);
        for _ in 0..8 {
            self.step(sys, t, z, t_e - t, tol);
            let g = sys.guard(t_e, &self.y_new[..ne]);
            let rate = sys.guard_rate(t_e, &self.y_new[..ne], &self.k[6][..ne]);
            if g.abs() < best.0 {
                best = (g.abs(), t_e);
            }
            let dt = if rate != 0.0 { -g / rate } else { 0.0 };
            if dt.abs() < 1e-13 || !dt.is_finite() {
                break;
            }
            t_e += dt;
        }
        if best.1 != t_e {
            t_e = best.1;
            self.step(sys, t, z, t_e - t, tol);
        }
        z.copy_from_slice(&self.y_new);
        t_e
    }
}

/// Step-size factor after a rejected step: the error controller's, or a tenth after a
/// non-finite error.
fn reject_factor(err: f64) -> f64 {
    if err.is_finite() {
        (0.9 * err.powf(-0.2)).clamp(0.2, 1.0)
    } else {
        0.1
    }
}

/// Step-size factor after an accepted step.
fn accept_factor(err: f64) -> f64 {
    (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0)
}

/// Where [`Stepper::advance`] (or [`Stepper::advance_to`]) stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Advanced {
    /// The state is at the requested time.
    Reached,
    /// A counted guard crossing ([`OdeSystem::counts`]) at time `t`, located as in
    /// [`Dopri::integrate`]; the state is the state at the crossing.
    Event { t: f64 },
    /// [`OdeSystem::fall`] reported a fall after an accepted step.
    Fell(Fall),
}

/// A stateful Dormand–Prince 5(4) integration with dense output and event location: the state
/// is advanced to one time after another ([`Stepper::advance`], [`Stepper::advance_to`]), the
/// step size carries over
/// from one call to the next, and a counted guard crossing stops it at the crossing's instant.
///
/// Step-size control uses the same error norm and factors as [`Dopri::integrate`]; a step that
/// would pass the requested time is cut short there, and a cut step does not shrink the step
/// size of the next call. Only [`Tolerances::rtol`], `atol`, `h_max` and `h_init` are used; the
/// caller's [`OdeSystem::fall`] decides how long a swing may last.
///
/// ```
/// use footfall_model::integrate::{Advanced, Dopri, Ending, OdeSystem, Stepper, Tolerances};
/// use footfall_model::Fall;
///
/// /// A ball dropped from 1 m; the guard is its height.
/// struct Ball;
/// impl OdeSystem for Ball {
///     fn dim(&self) -> usize { 2 }
///     fn n_err(&self) -> usize { 2 }
///     fn rhs(&mut self, _t: f64, z: &[f64], dz: &mut [f64]) { dz[0] = z[1]; dz[1] = -9.81; }
///     fn guard(&mut self, _t: f64, y: &[f64]) -> f64 { y[0] }
///     fn guard_rate(&mut self, _t: f64, _y: &[f64], dy: &[f64]) -> f64 { dy[0] }
///     fn counts(&mut self, _t: f64, _y: &[f64]) -> bool { true }
///     fn fall(&mut self, _t: f64, _y: &[f64]) -> Option<Fall> { None }
/// }
///
/// let tol = Tolerances::default();
/// let mut stepper = Stepper::new(2);
/// stepper.start(&mut Ball, 0.0, &[1.0, 0.0], &tol);
/// // ten ticks of 10 ms: still falling
/// for i in 1..=10 {
///     assert_eq!(stepper.advance_to(&mut Ball, i as f64 * 0.01, &tol), Ok(Advanced::Reached));
/// }
/// assert!((stepper.state()[0] - (1.0 - 0.5 * 9.81 * 0.01)).abs() < 1e-12);
/// // the ground is reached at sqrt(2 / g), within the next 1 s tick
/// let Ok(Advanced::Event { t }) = stepper.advance_to(&mut Ball, 1.1, &tol) else { panic!() };
/// assert!((t - (2.0f64 / 9.81).sqrt()).abs() < 1e-12);
/// assert!(stepper.state()[0].abs() < 1e-12);
/// // where one integration from the start finds it
/// let mut z = [1.0, 0.0];
/// let Ok(Ending::Touchdown { t: t_once }) = Dopri::new(2).integrate(&mut Ball, 0.0, &mut z, &tol)
/// else {
///     panic!()
/// };
/// assert!((t - t_once).abs() < 1e-12 && (stepper.state()[1] - z[1]).abs() < 1e-10);
/// ```
#[derive(Debug, Clone, Default)]
pub struct Stepper {
    dopri: Dopri,
    /// Time of the current state.
    t: f64,
    /// Next trial step, s (0 before the first start).
    h: f64,
    /// The guard at the current state.
    g_prev: f64,
}

impl Stepper {
    /// Buffers for vectors of length `dim`.
    pub fn new(dim: usize) -> Self {
        Stepper {
            dopri: Dopri::new(dim),
            ..Stepper::default()
        }
    }

    /// (Re)start at the state `y` at time `t`: evaluates the derivative and the guard there.
    /// The step size carries over from before (the first start takes `h_init`).
    pub fn start<S: OdeSystem>(&mut self, sys: &mut S, t: f64, y: &[f64], tol: &Tolerances) {
        let n = sys.dim();
        assert_eq!(y.len(), n, "Stepper::start: state length");
        self.dopri.resize(n);
        self.dopri.y_start.copy_from_slice(y);
        sys.rhs(t, y, &mut self.dopri.k[0]);
        self.dopri.stats.rhs_evals += 1;
        self.g_prev = sys.guard(t, &y[..sys.n_err()]);
        self.t = t;
        if self.h <= 0.0 {
            self.h = tol.h_init.min(tol.h_max);
        }
        sys.observe(t, y);
    }

    /// Time of the current state.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The current state.
    pub fn state(&self) -> &[f64] {
        &self.dopri.y_start
    }

    /// The derivative at the current state, as evaluated by [`Stepper::start`] or the last
    /// step. A caller that changes the system in a way it can apply to the derivative directly
    /// (a held force acts affinely on the accelerations) may update it here instead of
    /// restarting.
    pub fn derivative_mut(&mut self) -> &mut [f64] {
        &mut self.dopri.k[0]
    }

    /// Statistics since construction.
    pub fn stats(&self) -> Stats {
        self.dopri.stats
    }

    /// Advance the state to time `t_end`: [`Stepper::advance`] by `t_end - self.time()`.
    pub fn advance_to<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        tol: &Tolerances,
    ) -> Result<Advanced, IntegrateError> {
        self.advance(sys, t_end - self.t, tol)
    }

    /// Advance the state by `dt`, stopping early at the first counted guard crossing (a
    /// crossing from positive to non-positive over an accepted step, located on the dense
    /// output and refined by Newton on exact steps, as [`Dopri::integrate`] does) or when
    /// [`OdeSystem::fall`] reports a fall after an accepted step. Allocates nothing.
    ///
    /// Within a step, times are measured from the step's start (the location and the Newton
    /// refinement work on the offset into the step, exact to rounding of the offset, not of
    /// the absolute time); the clock advances by the steps taken.
    pub fn advance<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        dt: f64,
        tol: &Tolerances,
    ) -> Result<Advanced, IntegrateError> {
        let ne = sys.n_err();
        let d = &mut self.dopri;
        let mut used = 0.0;
        while used < dt {
            let remaining = dt - used;
            let clipped = self.h >= remaining;
            let h = if clipped { remaining } else { self.h };
            let mut local = FromStepStart {
                sys: &mut *sys,
                t0: self.t,
            };
            let y0 = std::mem::take(&mut d.y_start);
            let err = d.step(&mut local, 0.0, &y0, h, tol);
            d.y_start = y0;
            if err.is_nan() || err > 1.0 {
                d.stats.rejected += 1;
                self.h = h * reject_factor(err);
                if self.h <= 1e-14 {
                    return Err(IntegrateError::StepUnderflow { t: self.t });
                }
                continue;
            }
            d.stats.accepted += 1;
            let g_new = local.guard(h, &d.y_new[..ne]);
            if self.g_prev > 0.0 && g_new <= 0.0 {
                if let Some(tau) = d.locate(&mut local, 0.0, h, self.g_prev, g_new) {
                    let mut y = std::mem::take(&mut d.y_start);
                    let tau = d.refine(&mut local, 0.0, tau, &mut y, tol);
                    d.y_start = y;
                    d.k.swap(0, 6);
                    self.t += tau;
                    self.g_prev = 0.0;
                    sys.observe(self.t, &d.y_start);
                    return Ok(Advanced::Event { t: self.t });
                }
            }
            std::mem::swap(&mut d.y_start, &mut d.y_new);
            d.k.swap(0, 6);
            used += h;
            self.t += h;
            self.g_prev = g_new;
            sys.observe(self.t, &d.y_start);
            let fac = accept_factor(err);
            let next = (h * fac).min(tol.h_max);
            // a step cut short by the end of the interval says nothing against the longer step
            self.h = if clipped && fac >= 1.0 {
                self.h.max(next)
            } else {
                next
            };
            if let Some(f) = sys.fall(self.t, &d.y_start[..ne]) {
                return Ok(Advanced::Fell(f));
            }
        }
        Ok(Advanced::Reached)
    }
}

/// A system seen from the start `t0` of a step: the shared stepper, dense output and event
/// location work on the offset into the step, the system gets the absolute time.
struct FromStepStart<'a, S> {
    sys: &'a mut S,
    t0: f64,
}

impl<S: OdeSystem> OdeSystem for FromStepStart<'_, S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn n_err(&self) -> usize {
        self.sys.n_err()
    }
    fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) {
        self.sys.rhs(self.t0 + t, z, dz)
    }
    fn guard(&mut self, t: f64, y: &[f64]) -> f64 {
        self.sys.guard(self.t0 + t, y)
    }
    fn guard_rate(&mut self, t: f64, y: &[f64], dy: &[f64]) -> f64 {
        self.sys.guard_rate(self.t0 + t, y, dy)
    }
    fn counts(&mut self, t: f64, y: &[f64]) -> bool {
        self.sys.counts(self.t0 + t, y)
    }
    fn fall(&mut self, t: f64, y: &[f64]) -> Option<Fall> {
        self.sys.fall(self.t0 + t, y)
    }
    fn observe(&mut self, t: f64, z: &[f64]) {
        self.sys.observe(self.t0 + t, z)
    }
}
