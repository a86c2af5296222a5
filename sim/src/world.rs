//! Ground truth: one walker on its terrain, integrated tick by tick under the controller's held
//! output.
//!
//! The swing phase (3.5) runs under a generalized force that the caller holds constant over each
//! [`World::advance`] (the zero-order hold of a controller running at its feedback rate). The
//! integrator is the model crate's stateful [`Stepper`] (the Dormand–Prince 5(4) pair of the
//! Poincaré map, advanced to one tick's end after another) with the same event location:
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
//! map (3.12), (4.1) with the impulses and relabels the legs (or
//! [`World::apply_impact_slipping`], which also lets the new stance foot slip along the ground:
//! the simulated robot's odometry error, [`crate::OdometryError`]).

use footfall_model::chain::ChainData;
use footfall_model::models::{angular_momentum_about, check_inputs, FullState};
use footfall_model::terrain::Terrain;
use footfall_model::{AnyWalker, Fall, Walker, MAX_LINKS};
use num_dual::Dual64;

use footfall_model::integrate::{Advanced, OdeSystem, Stepper, Tolerances};

use crate::SimError;

/// Longest integrated vector: [φ, φ̇] of the dynamic links.
const DIM: usize = 2 * MAX_LINKS;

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
    /// World time of the last impact, s.
    t_impact: f64,
    t_since_impact: f64,
    step: u64,
    phase: Phase,
    chain_data: ChainData,
    /// The swing's integrator; its clock is the world time.
    stepper: Stepper,
    /// The held force that the stepper's derivative was evaluated with.
    force: [f64; MAX_LINKS],
    /// Whether the stepper's state and derivative describe the current state and held force,
    /// with `chain_data` holding the factor of M at that state.
    primed: bool,
}

impl World {
    /// A world at touchdown 0: the pre-impact state rebuilt from the section state `x0` (4.5),
    /// then the impact map applied with the controls `u0`; the swing of step 0 starts at t = 0.
    pub fn new(walker: AnyWalker, x0: &[f64], u0: &[f64]) -> Result<World, SimError> {
        Self::with_settings(walker, x0, u0, WorldSettings::default())
    }

    /// The joints' actuators deliver the commanded generalized force `force` (absolute
    /// coordinates) within their speed-torque envelopes at the joints' rates now: each joint's
    /// torque clamped to its envelope (the 5-link's [`FiveLink::actuators`]; unlimited for the
    /// other models and an ideal 5-link). Held over the tick like the command (a drive at the
    /// control rate).
    ///
    /// [`FiveLink::actuators`]: footfall_model::models::five_link::FiveLink::actuators
    pub fn deliver(&self, force: &mut [f64]) {
        let k = force.len();
        self.walker.clamp_to_actuators(force, &self.q.dphi[..k]);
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
            t_impact: 0.0,
            t_since_impact: 0.0,
            step: 0,
            phase: Phase::AtTouchdown { t: 0.0 },
            chain_data,
            stepper: Stepper::new(2 * k),
            force: [0.0; MAX_LINKS],
            primed: false,
            walker,
        };
        world.impact(u0, 0.0)?;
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
        let mut delivered = [0.0; MAX_LINKS];
        delivered[..k].copy_from_slice(force);
        self.deliver(&mut delivered[..k]);
        let force = &delivered[..k];
        if force != &self.force[..k] {
            if self.primed {
                // φ̈ is affine in the force: f(y0) under the new force is the old one plus
                // M⁻¹ ΔQ, with M factorized at y0 by the evaluation that produced f(y0)
                let mut dq = [0.0; MAX_LINKS];
                for i in 0..k {
                    dq[i] = force[i] - self.force[i];
                }
                self.walker
                    .chain()
                    .solve_mass(&self.chain_data, &mut dq[..k]);
                let f0 = self.stepper.derivative_mut();
                for i in 0..k {
                    f0[k + i] += dq[i];
                }
            }
            self.force[..k].copy_from_slice(force);
        }
        let tol = self.tolerances();
        let t_impact = self.t_impact;
        let World {
            walker,
            settings,
            q,
            u,
            stepper,
            chain_data,
            force: held,
            t,
            primed,
            ..
        } = self;
        let mut sys = Swing {
            walker,
            data: chain_data,
            q,
            u,
            force: &held[..k],
            k,
            t_impact,
            t_max: settings.t_max,
            kind: EventKind::Touchdown,
        };
        if !*primed {
            let mut y = [0.0; DIM];
            y[..k].copy_from_slice(&sys.q.phi[..k]);
            y[k..2 * k].copy_from_slice(&sys.q.dphi[..k]);
            stepper.start(&mut sys, *t, &y[..2 * k], &tol);
            *primed = true;
        }
        let outcome = match stepper.advance(&mut sys, dt, &tol) {
            Ok(o) => o,
            Err(e) => {
                tracing::warn!(t = *t, force = ?force, "World::advance: {e}");
                let fall = Fall::Diverged { t: *t };
                self.phase = Phase::Fell(fall);
                return Advance::Fell(fall);
            }
        };
        let kind = sys.kind;
        set_state(q, stepper.state(), k);
        *t = stepper.time();
        self.t_since_impact = self.t - self.t_impact;
        match outcome {
            Advanced::Reached => Advance::Ran,
            Advanced::Event { .. } => {
                self.primed = false;
                let t = self.t;
                match kind {
                    EventKind::Touchdown => {
                        self.phase = Phase::AtTouchdown { t };
                        Advance::Touchdown { t }
                    }
                    EventKind::Stand => {
                        self.phase = Phase::Stood { t };
                        Advance::Stood { t }
                    }
                }
            }
            Advanced::Fell(f) => {
                self.phase = Phase::Fell(f);
                Advance::Fell(f)
            }
        }
    }

    /// The integrator settings of [`WorldSettings`].
    fn tolerances(&self) -> Tolerances {
        let s = &self.settings;
        Tolerances {
            rtol: s.rtol,
            atol: s.atol,
            h_max: s.h_max,
            h_init: 1e-3,
            t_max: s.t_max,
            ..Tolerances::default()
        }
    }

    /// After [`Advance::Touchdown`]: apply the impact map with the step's controls `u` (its
    /// impulses act here, its gains in the swing that follows), relabel the legs and start the
    /// next step.
    pub fn apply_impact(&mut self, u: &[f64]) -> Result<(), SimError> {
        self.apply_impact_slipping(u, 0.0).map(|_| ())
    }

    /// [`World::apply_impact`] with the new stance foot slipping `slip_m` along the ground
    /// (positive along +x) as it lands: the whole post-impact body moves by the slip in x, and
    /// the foot stays on the true ground (its z the terrain's height at the new x). A slip that
    /// would carry the new stance foot or the trailing foot across a terrain discontinuity (a
    /// vertical face or a gap) is not applied. Returns the slip applied, m.
    pub fn apply_impact_slipping(&mut self, u: &[f64], slip_m: f64) -> Result<f64, SimError> {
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
        self.impact(u, slip_m)
    }

    /// Move the post-impact body by `dx` along the ground (see
    /// [`World::apply_impact_slipping`]); returns the slip applied.
    fn slip(&mut self, dx: f64) -> f64 {
        if dx == 0.0 || !dx.is_finite() {
            return 0.0;
        }
        let terrain = self.walker.terrain();
        let base = self.q.base;
        let trailing = self.swing_foot();
        let crossed = [base[0], trailing[0]]
            .into_iter()
            .find_map(|x| discontinuity_between(terrain, x, x + dx));
        if let Some(at) = crossed {
            tracing::debug!(
                step = self.step,
                slip = dx,
                at,
                "a slip across a terrain discontinuity: not applied"
            );
            return 0.0;
        }
        let x = base[0] + dx;
        self.q.base = [x, terrain.height(x)];
        dx
    }

    fn impact(&mut self, u: &[f64], slip_m: f64) -> Result<f64, SimError> {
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
        let slipped = self.slip(slip_m);
        self.u.copy_from_slice(u);
        self.step += 1;
        self.t_impact = self.t;
        self.t_since_impact = 0.0;
        self.phase = Phase::Swing;
        self.primed = false;
        let g = self.walker.guard(&self.q, &self.u);
        // the trailing foot stays down under a body moving backwards: the walker stands at once
        if g <= 0.0 && hip_velocity_x(&self.walker, &self.q) < 0.0 {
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
        Ok(slipped)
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
        self.stepper.stats().rhs_evals as u64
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

/// The first terrain discontinuity between `a` and `b` (either order, ends included): the x of
/// a vertical face of the profile or the near edge of a gap.
fn discontinuity_between(terrain: &Terrain, a: f64, b: f64) -> Option<f64> {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let face = terrain
        .profile
        .windows(2)
        .filter(|w| w[0][0] == w[1][0] && w[0][1] != w[1][1])
        .map(|w| w[0][0])
        .find(|&x| lo <= x && x <= hi);
    let gap = terrain
        .gaps
        .iter()
        .find(|g| g[0] <= hi && g[1] >= lo)
        .map(|g| g[0]);
    face.or(gap)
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

/// What a counted guard crossing is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum EventKind {
    Touchdown,
    Stand,
}

/// The swing dynamics under a held generalized force as an [`OdeSystem`] on y = [φ, φ̇] of the
/// dynamic links: φ̈ from the chain's forward dynamics (joint friction included there). With
/// the force held the system is autonomous; its clock is the world time.
struct Swing<'a> {
    walker: &'a AnyWalker,
    data: &'a mut ChainData,
    /// The full state whose stance foot and non-integrated links the guard reads.
    q: &'a FullState<f64>,
    u: &'a [f64],
    /// Absolute generalized forces on the dynamic links (length `k`).
    force: &'a [f64],
    /// Number of dynamic links.
    k: usize,
    /// World time of the impact that started the swing, s.
    t_impact: f64,
    /// A swing without touchdown for this long is a fall, s.
    t_max: f64,
    /// The classification of the last counted crossing, set by [`OdeSystem::counts`].
    kind: EventKind,
}

impl OdeSystem for Swing<'_> {
    fn dim(&self) -> usize {
        2 * self.k
    }

    fn n_err(&self) -> usize {
        2 * self.k
    }

    #[inline]
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let k = self.k;
        let (phi, dphi) = y.split_at(k);
        dy[..k].copy_from_slice(&dphi[..k]);
        self.walker.chain().forward_dynamics(
            self.data,
            phi,
            &dphi[..k],
            self.force,
            &mut dy[k..2 * k],
        );
    }

    fn guard(&mut self, _t: f64, y: &[f64]) -> f64 {
        guard_at(self.walker, self.q, self.u, y, self.k)
    }

    fn guard_rate(&mut self, _t: f64, y: &[f64], dy: &[f64]) -> f64 {
        guard_rate(self.walker, self.q, self.u, y, dy, self.k)
    }

    /// A touchdown if the walker counts it; a stand if the foot came down behind the stance
    /// foot with the hip moving backwards; otherwise a scuff, which does not count.
    fn counts(&mut self, _t: f64, y: &[f64]) -> bool {
        let w = self.walker;
        let s = with_y(self.q, y, self.k);
        if w.counts(&s, self.u) {
            self.kind = EventKind::Touchdown;
            return true;
        }
        let foot = w.chain().end_effector(s.base, &s.phi[..s.n]);
        let stand = foot[0] < s.base[0] - STAND_MARGIN_M && hip_velocity_x(w, &s) < 0.0;
        if stand {
            self.kind = EventKind::Stand;
        }
        stand
    }

    fn fall(&mut self, t: f64, y: &[f64]) -> Option<Fall> {
        let s = with_y(self.q, y, self.k);
        self.walker.fall(t, &s).or_else(|| {
            (t - self.t_impact >= self.t_max).then_some(Fall::NoTouchdown { t_max: self.t_max })
        })
    }
}
