//! Ground truth: one walker on its terrain, integrated tick by tick under the controller's held
//! output.
//!
//! The swing phase (3.5) runs under a generalized force that the caller holds constant over each
//! [`World::advance`] (the zero-order hold of a controller running at its feedback rate). The
//! integrator is the Dormand–Prince 5(4) pair of the model crate with the same event location:
//! a sign change of the guard φ (4.8) over an accepted step is bracketed on the dense output,
//! then moved by Newton iterations on exact Runge–Kutta steps until the time changes by less than
//! 1e-13 s, so touchdowns happen at their true instant and not at tick boundaries.
//!
//! A crossing of the guard is classified as in the model: a touchdown if the walker counts it
//! ([`Walker::counts`], the foot ahead by the minimum step); a *stand* if the foot came down
//! behind the stance foot while the hip moves backwards (the walker did not vault over its
//! stance leg and fell back into double support); otherwise a scuff (the straight-legged swing
//! foot brushing the ground just after impact or at mid-stance, the hip still moving forward),
//! which is ignored as `poincare::step` ignores it.
//!
//! At a touchdown the world stops in the pre-impact state; the caller reads the section state
//! (4.5), picks the step's controls and calls [`World::apply_impact`], which applies the impact
//! map (3.12), (4.1) with the impulses and relabels the legs.

use footfall_model::chain::ChainData;
use footfall_model::models::{angular_momentum_about, check_inputs, FullState};
use footfall_model::{AnyWalker, Fall, Walker, MAX_LINKS};
use num_dual::Dual64;

use crate::integrator::{Dynamics, Stepper, DIM};
use crate::SimError;

/// What one [`World::advance`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Advance {
    /// Integrated the whole interval; the walker is still in its swing.
    Ran,
    /// The swing foot touched the ground at world time `t` (s). The state is the pre-impact state
    /// at that instant; call [`World::apply_impact`] to continue.
    Touchdown { t: f64 },
    /// The walker fell back into double support at world time `t` (s): the trailing foot touched
    /// down behind the stance foot while the body moved backwards. It now stands; the world no
    /// longer integrates.
    Stood { t: f64 },
    /// The walker fell (times in the [`Fall`] are world times). The world no longer integrates.
    Fell(Fall),
}

/// Integrator and event settings of a [`World`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldSettings {
    /// Relative tolerance of the step-size control.
    pub rtol: f64,
    /// Absolute tolerance of the step-size control.
    pub atol: f64,
    /// Largest integrator step, s (bounds how long a scuff can hide inside one step).
    pub h_max: f64,
    /// A swing without touchdown for this long is a fall, s.
    pub t_max: f64,
}

impl Default for WorldSettings {
    fn default() -> Self {
        WorldSettings {
            rtol: 1e-10,
            atol: 1e-12,
            h_max: 5e-3,
            t_max: 5.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Swing,
    AtTouchdown { t: f64 },
    Stood { t: f64 },
    Fell(Fall),
}

/// The simulated robot's ground truth: an [`AnyWalker`] on its terrain, its full hybrid state,
/// the time, the time since the last impact and the step index.
///
/// ```
/// use footfall_model::gait::starting_gait;
/// use footfall_model::poincare::Settings;
/// use footfall_model::{ModelKind, Walker};
/// use footfall_sim::{Advance, World};
///
/// let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0524, &Settings::default()).unwrap();
/// let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
/// let zero = [0.0; 2];
/// let t = loop {
///     if let Advance::Touchdown { t } = world.advance(1e-3, &zero) {
///         break t;
///     }
/// };
/// // one passive step: the same section state, a step length further
/// let x = world.section_state(&gait.u);
/// assert!((t - gait.period_s).abs() < 1e-8);
/// assert!((x[1] - gait.x[1]).abs() < 1e-8);
/// ```
#[derive(Debug, Clone)]
pub struct World {
    walker: AnyWalker,
    settings: WorldSettings,
    q: FullState<f64>,
    /// Number of dynamic (integrated) links.
    k: usize,
    /// Controls of the current step (its guard may depend on them).
    u: Vec<f64>,
    t: f64,
    t_since_impact: f64,
    step: u64,
    phase: Phase,
    chain_data: ChainData,
    stepper: Stepper,
    /// The held force that `stepper.k[0]` was evaluated with.
    force: [f64; MAX_LINKS],
    /// Whether `stepper.y_start` and `stepper.k[0]` describe the current state and held force,
    /// with `chain_data` holding the factor of M at that state.
    primed: bool,
    /// The guard at the current state.
    g_prev: f64,
    /// Next trial step, s.
    h: f64,
}

impl World {
    /// A world at touchdown 0: the pre-impact state rebuilt from the section state `x0` (4.5),
    /// then the impact map applied with the controls `u0`; the swing of step 0 starts at t = 0.
    pub fn new(walker: AnyWalker, x0: &[f64], u0: &[f64]) -> Result<World, SimError> {
        Self::with_settings(walker, x0, u0, WorldSettings::default())
    }

    /// [`World::new`] with explicit integrator settings.
    pub fn with_settings(
        walker: AnyWalker,
        x0: &[f64],
        u0: &[f64],
        settings: WorldSettings,
    ) -> Result<World, SimError> {
        check_inputs(&walker, x0, u0)?;
        let n = walker.chain().dof();
        let k = walker.chain().dynamic_dof();
        let mut q = FullState::<f64>::zeros(n);
        walker.unproject(x0, &mut q)?;
        let chain_data = walker.chain().create_data();
        let mut world = World {
            settings,
            q,
            k,
            u: u0.to_vec(),
            t: 0.0,
            t_since_impact: 0.0,
            step: 0,
            phase: Phase::AtTouchdown { t: 0.0 },
            chain_data,
            stepper: Stepper::new(),
            force: [0.0; MAX_LINKS],
            primed: false,
            g_prev: 0.0,
            h: settings.h_max.min(1e-3),
            walker,
        };
        world.impact(u0)?;
        world.step = 0;
        Ok(world)
    }

    /// Integrate the true dynamics for `dt` seconds with the generalized force `force` held
    /// constant (absolute coordinates of the dynamic links, as [`Walker::control_force`] writes
    /// them; joint friction is added by the chain). Stops early at a touchdown, a stand or a
    /// fall, at the located instant; [`World::time`] then says how much of `dt` was used.
    ///
    /// After a touchdown (before [`World::apply_impact`]), a stand or a fall it integrates
    /// nothing and returns the same outcome again. Allocates nothing.
    ///
    /// # Panics
    /// If `force` does not have one entry per dynamic link, or has a non-finite entry (a bug in
    /// the caller's controller, not a state of the robot).
    pub fn advance(&mut self, dt: f64, force: &[f64]) -> Advance {
        match self.phase {
            Phase::Swing => {}
            Phase::AtTouchdown { t } => return Advance::Touchdown { t },
            Phase::Stood { t } => return Advance::Stood { t },
            Phase::Fell(f) => return Advance::Fell(f),
        }
        let k = self.k;
        let n2 = 2 * k;
        assert_eq!(
            force.len(),
            k,
            "World::advance: one generalized force per dynamic link"
        );
        assert!(
            force.iter().all(|f| f.is_finite()),
            "World::advance: non-finite force {force:?}"
        );
        if dt.is_nan() || dt <= 0.0 {
            return Advance::Ran;
        }
        if force != &self.force[..k] {
            if self.primed {
                // φ̈ is affine in the force: f(y0) under the new force is the old one plus
                // M⁻¹ ΔQ, with M factorized at y0 by the evaluation that produced k[0]
                let mut dq = [0.0; MAX_LINKS];
                for i in 0..k {
                    dq[i] = force[i] - self.force[i];
                }
                self.walker
                    .chain()
                    .solve_mass(&self.chain_data, &mut dq[..k]);
                for i in 0..k {
                    self.stepper.k[0][k + i] += dq[i];
                }
            }
            self.force[..k].copy_from_slice(force);
        }
        let World {
            walker,
            settings,
            q,
            u,
            stepper,
            chain_data,
            force: held,
            ..
        } = self;
        let mut sys = Dynamics {
            chain: walker.chain(),
            data: chain_data,
            force: &held[..k],
            k,
        };
        if !self.primed {
            stepper.y_start[..k].copy_from_slice(&q.phi[..k]);
            stepper.y_start[k..n2].copy_from_slice(&q.dphi[..k]);
            stepper.start(&mut sys, n2);
            self.primed = true;
        }
        let mut used = 0.0;
        while used < dt {
            let remaining = dt - used;
            let clipped = self.h >= remaining;
            let h = if clipped { remaining } else { self.h };
            let err = stepper.step(&mut sys, n2, h, settings.rtol, settings.atol);
            if err.is_nan() || err > 1.0 {
                let fac = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 1.0)
                } else {
                    0.1
                };
                self.h = h * fac;
                assert!(
                    self.h > 1e-14,
                    "World::advance: step size underflow at t = {} (force {force:?})",
                    self.t
                );
                continue;
            }
            // accepted: look for a guard crossing over [0, h]
            let g_new = guard_at(walker, q, u, &stepper.y_new[..n2], k);
            if self.g_prev > 0.0 && g_new <= 0.0 {
                if let Some(event) = locate(walker, q, u, stepper, k, h, self.g_prev, g_new) {
                    let te = refine(
                        &mut sys,
                        walker,
                        q,
                        u,
                        stepper,
                        k,
                        event.theta * h,
                        settings,
                    );
                    set_state(q, &stepper.y_new[..n2], k);
                    self.t += te;
                    self.t_since_impact += te;
                    self.g_prev = 0.0;
                    self.primed = false;
                    let t = self.t;
                    self.phase = match event.kind {
                        EventKind::Touchdown => Phase::AtTouchdown { t },
                        EventKind::Stand => Phase::Stood { t },
                    };
                    return match event.kind {
                        EventKind::Touchdown => Advance::Touchdown { t },
                        EventKind::Stand => Advance::Stood { t },
                    };
                }
            }
            stepper.accept(n2);
            set_state(q, &stepper.y_start[..n2], k);
            used += h;
            self.t += h;
            self.t_since_impact += h;
            self.g_prev = g_new;
            let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
            let next = (h * fac).min(settings.h_max);
            // a step cut short by the end of the tick says nothing against the longer step
            self.h = if clipped && fac >= 1.0 {
                self.h.max(next)
            } else {
                next
            };
            if let Some(f) = walker.fall(self.t, q) {
                self.phase = Phase::Fell(f);
                return Advance::Fell(f);
            }
            if self.t_since_impact >= settings.t_max {
                let f = Fall::NoTouchdown {
                    t_max: settings.t_max,
                };
                self.phase = Phase::Fell(f);
                return Advance::Fell(f);
            }
        }
        Advance::Ran
    }

    /// After [`Advance::Touchdown`]: apply the impact map with the step's controls `u` (its
    /// impulses act here, its gains in the swing that follows), relabel the legs and start the
    /// next step.
    pub fn apply_impact(&mut self, u: &[f64]) -> Result<(), SimError> {
        match self.phase {
            Phase::AtTouchdown { .. } => {}
            Phase::Swing => return Err(SimError::NotAtTouchdown("in a swing")),
            Phase::Stood { .. } => return Err(SimError::NotAtTouchdown("standing")),
            Phase::Fell(_) => return Err(SimError::NotAtTouchdown("fallen")),
        }
        footfall_model::check_finite("control", self.walker.control_names(), u)?;
        if u.len() != self.walker.nu() {
            return Err(footfall_model::ModelError::Dimension {
                what: "control u",
                got: u.len(),
                expected: self.walker.nu(),
            }
            .into());
        }
        self.impact(u)
    }

    fn impact(&mut self, u: &[f64]) -> Result<(), SimError> {
        let mut q_plus = FullState::<f64>::zeros(self.q.n);
        self.walker.impact(&self.q, u, &mut q_plus);
        let finite = q_plus.phi[..q_plus.n]
            .iter()
            .chain(&q_plus.dphi[..q_plus.n])
            .chain(&q_plus.base)
            .all(|v| v.is_finite());
        if !finite {
            return Err(SimError::NonFinite("post-impact state"));
        }
        self.walker.check_swing(&q_plus, u)?;
        self.q = q_plus;
        self.u.copy_from_slice(u);
        self.step += 1;
        self.t_since_impact = 0.0;
        self.phase = Phase::Swing;
        self.primed = false;
        self.g_prev = self.walker.guard(&self.q, &self.u);
        // the trailing foot stays down under a body moving backwards: the walker stands at once
        if self.g_prev <= 0.0 && hip_velocity_x(&self.walker, &self.q) < 0.0 {
            let k = self.k;
            let mut y = [0.0; DIM];
            y[..k].copy_from_slice(&self.q.phi[..k]);
            y[k..2 * k].copy_from_slice(&self.q.dphi[..k]);
            // the guard is a function of the configuration: φ̈ does not enter its rate
            let mut dy = [0.0; DIM];
            dy[..k].copy_from_slice(&self.q.dphi[..k]);
            let rate = guard_rate(&self.walker, &self.q, &self.u, &y[..2 * k], &dy[..2 * k], k);
            let foot = self.swing_foot();
            if rate <= 0.0 && foot[0] < self.q.base[0] - STAND_MARGIN_M {
                self.phase = Phase::Stood { t: self.t };
            }
        }
        Ok(())
    }

    /// A push: a horizontal impulse `impulse_x` (N s, positive along +x) at the hip, with the
    /// stance foot held by the ground. The link rates change by Δφ̇ = M⁻¹ Jᵀ p (absolute
    /// coordinates, J the hip's Jacobian, p = [impulse_x, 0]). The ground takes the reaction
    /// impulse at the stance foot, so the angular momentum about the stance foot changes by
    /// exactly r_hip × p, and the linear momentum by p plus the ground's impulse.
    ///
    /// Ignored once the walker stands or has fallen.
    pub fn push(&mut self, impulse_x: f64) {
        if matches!(self.phase, Phase::Stood { .. } | Phase::Fell(_)) || !impulse_x.is_finite() {
            return;
        }
        let k = self.k;
        let chain = self.walker.chain();
        let mut ddphi = [0.0; MAX_LINKS];
        let zero = [0.0; MAX_LINKS];
        // factorizes M_abs at the current configuration
        chain.forward_dynamics(
            &mut self.chain_data,
            &self.q.phi[..k],
            &self.q.dphi[..k],
            &zero[..k],
            &mut ddphi[..k],
        );
        let mut rhs = [0.0; MAX_LINKS];
        for b in 0..self.walker.hip_joint().min(k) {
            // ∂hip/∂φ_b = a_b [-cos φ_b, -sin φ_b]
            rhs[b] = -chain.links()[b].a * self.q.phi[b].cos() * impulse_x;
        }
        chain.solve_mass(&self.chain_data, &mut rhs[..k]);
        for b in 0..k {
            self.q.dphi[b] += rhs[b];
        }
        self.primed = false;
    }

    /// The true full state (absolute link angles and rates, stance foot position).
    pub fn state(&self) -> &FullState<f64> {
        &self.q
    }

    /// World time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Time since the last impact, s (the `t` of [`Walker::control_force`]).
    pub fn time_since_impact(&self) -> f64 {
        self.t_since_impact
    }

    /// Index of the current step: 0 during the swing after touchdown 0, n after the n-th
    /// [`World::apply_impact`].
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// The controls of the current step.
    pub fn controls(&self) -> &[f64] {
        &self.u
    }

    /// Total mechanical energy 𝒯 + 𝒰, J.
    pub fn energy(&self) -> f64 {
        self.walker.energy(&self.q)
    }

    /// Angular momentum of the whole body about a point, kg m²/s.
    pub fn angular_momentum_about(&self, p: [f64; 2]) -> f64 {
        angular_momentum_about(self.walker.chain(), &self.q, p)
    }

    /// Hip position (x, z), m.
    pub fn hip(&self) -> [f64; 2] {
        let q = &self.q;
        self.walker
            .chain()
            .joint(q.base, &q.phi[..q.n], self.walker.hip_joint())
    }

    /// Stance foot position (x, z), m.
    pub fn stance_foot(&self) -> [f64; 2] {
        self.q.base
    }

    /// Swing foot position (the distal end of the chain), m.
    pub fn swing_foot(&self) -> [f64; 2] {
        let q = &self.q;
        self.walker.chain().end_effector(q.base, &q.phi[..q.n])
    }

    pub fn walker(&self) -> &AnyWalker {
        &self.walker
    }

    /// Right-hand-side evaluations of the dynamics since construction (a cost diagnostic).
    pub fn rhs_evals(&self) -> u64 {
        self.stepper.rhs_evals
    }

    pub fn settings(&self) -> &WorldSettings {
        &self.settings
    }

    /// Whether the walker stands (after [`Advance::Stood`]).
    pub fn is_standing(&self) -> bool {
        matches!(self.phase, Phase::Stood { .. })
    }

    /// Whether the world waits for [`World::apply_impact`] (after [`Advance::Touchdown`]).
    pub fn at_touchdown(&self) -> bool {
        matches!(self.phase, Phase::AtTouchdown { .. })
    }

    /// The section coordinates D(q) (4.5) of the current state; meaningful right after
    /// [`Advance::Touchdown`], where the state is the pre-impact state.
    pub fn section_state(&self, u: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.walker.nx()];
        self.section_state_into(u, &mut x);
        x
    }

    /// [`World::section_state`] into a caller's buffer of length n_x.
    pub fn section_state_into(&self, u: &[f64], x: &mut [f64]) {
        self.walker.project(&self.q, u, x);
    }
}

fn set_state(q: &mut FullState<f64>, y: &[f64], k: usize) {
    q.phi[..k].copy_from_slice(&y[..k]);
    q.dphi[..k].copy_from_slice(&y[k..2 * k]);
}

fn with_y(q: &FullState<f64>, y: &[f64], k: usize) -> FullState<f64> {
    let mut s = *q;
    set_state(&mut s, y, k);
    s
}

fn guard_at(w: &AnyWalker, q: &FullState<f64>, u: &[f64], y: &[f64], k: usize) -> f64 {
    w.guard(&with_y(q, y, k), u)
}

/// dφ/dt along the flow at y, with dy = f(y).
fn guard_rate(
    w: &AnyWalker,
    q: &FullState<f64>,
    u: &[f64],
    y: &[f64],
    dy: &[f64],
    k: usize,
) -> f64 {
    let mut qd = with_y(q, y, k).cast::<Dual64>();
    for i in 0..k {
        qd.phi[i].eps = dy[i];
        qd.dphi[i].eps = dy[k + i];
    }
    let mut ud = [Dual64::from(0.0); 2 * DIM];
    for (d, v) in ud.iter_mut().zip(u) {
        *d = Dual64::from(*v);
    }
    w.guard(&qd, &ud[..u.len()]).eps
}

/// How far behind the stance foot the swing foot must come down to make a stand, m. The straight
/// legs of the CGW pass through each other at mid-stance, where the swing foot grazes the ground
/// exactly at the stance foot; falling back through that configuration is not a stand.
pub const STAND_MARGIN_M: f64 = 0.01;

/// Horizontal velocity of the hip, m/s.
fn hip_velocity_x(w: &AnyWalker, q: &FullState<f64>) -> f64 {
    let links = w.chain().links();
    (0..w.hip_joint())
        .map(|b| -links[b].a * q.phi[b].cos() * q.dphi[b])
        .sum()
}

enum EventKind {
    Touchdown,
    Stand,
}

struct Event {
    theta: f64,
    kind: EventKind,
}

/// Root of the guard on the dense output of the last step (Illinois on θ ∈ [0, 1], as the model
/// integrator), classified at the root; `None` for a scuff.
#[allow(clippy::too_many_arguments)]
fn locate(
    w: &AnyWalker,
    q: &FullState<f64>,
    u: &[f64],
    st: &mut Stepper,
    k: usize,
    h: f64,
    g0: f64,
    g1: f64,
) -> Option<Event> {
    let n2 = 2 * k;
    let (mut a, mut b, mut ga, mut gb) = (0.0, 1.0, g0, g1);
    let mut side = 0;
    let mut theta = 1.0;
    for _ in 0..100 {
        theta = (a * gb - b * ga) / (gb - ga);
        if !(theta > a && theta < b) {
            theta = 0.5 * (a + b);
        }
        st.interpolate(n2, h, theta);
        let g = guard_at(w, q, u, &st.dense[..n2], k);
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
    st.interpolate(n2, h, theta);
    let s = with_y(q, &st.dense[..n2], k);
    if w.counts(&s, u) {
        return Some(Event {
            theta,
            kind: EventKind::Touchdown,
        });
    }
    // fell back: the foot came down behind the stance foot with the hip moving backwards
    let chain = w.chain();
    let foot = chain.end_effector(s.base, &s.phi[..s.n]);
    let hip_vx = hip_velocity_x(w, &s);
    (foot[0] < s.base[0] - STAND_MARGIN_M && hip_vx < 0.0).then_some(Event {
        theta,
        kind: EventKind::Stand,
    })
}

/// Newton on exact RK steps from the start of the last step to the guard's root near `t_e`;
/// leaves the state at the root in `st.y_new` and returns the time from the step's start.
#[allow(clippy::too_many_arguments)]
fn refine(
    sys: &mut Dynamics<'_>,
    w: &AnyWalker,
    q: &FullState<f64>,
    u: &[f64],
    st: &mut Stepper,
    k: usize,
    mut t_e: f64,
    settings: &WorldSettings,
) -> f64 {
    let n2 = 2 * k;
    let mut best = (f64::INFINITY, t_e);
    for _ in 0..8 {
        st.step(sys, n2, t_e, settings.rtol, settings.atol);
        let g = guard_at(w, q, u, &st.y_new[..n2], k);
        let rate = guard_rate(w, q, u, &st.y_new[..n2], &st.k[6][..n2], k);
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
        st.step(sys, n2, t_e, settings.rtol, settings.atol);
    }
    t_e
}
