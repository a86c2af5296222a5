//! The walking models and what they share: the full hybrid state, the impact map of
//! (3.6)-(3.12) with once-per-step impulses (4.1), the section geometry behind D / D⁻¹ (4.5),
//! and the touchdown guard φ (4.8).
//!
//! Every model implements [`Walker`]. Its maps (D, D⁻¹, M, φ) are generic over the scalar
//! [`Num`] so that their Jacobians come exactly from dual numbers; its continuous controller is
//! generic for the same reason.
//!
//! Conventions: angles are absolute link angles φ from the world vertical (φ = 0 up, positive
//! leaning back towards -x, the thesis' e(φ) = [-sin φ, cos φ]); the state stores them with their
//! rates and the stance foot position `base` = (x, z).

pub mod cgw;
pub mod five_link;
mod five_link_jacobian;
pub mod nip;
pub mod reference;

use crate::ad::{c, Num};
use crate::chain::{cross, solve_dense, Chain};
use crate::terrain::{Ground, Terrain};
use crate::{Fall, ModelError, MAX_LINKS};
use num_dual::Dual64;

pub use cgw::CompassGait;
pub use five_link::FiveLink;
pub use nip::InvertedPendulum;

/// The full hybrid state q = [φ, φ̇, x, z] of a chain of `n` links pinned at `base`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullState<T> {
    pub n: usize,
    pub phi: [T; MAX_LINKS],
    pub dphi: [T; MAX_LINKS],
    pub base: [T; 2],
}

impl<T: Num> FullState<T> {
    pub fn zeros(n: usize) -> Self {
        FullState {
            n,
            phi: [c(0.0); MAX_LINKS],
            dphi: [c(0.0); MAX_LINKS],
            base: [c(0.0); 2],
        }
    }

    /// Length of the flat layout [φ (n), φ̇ (n), x, z].
    pub fn flat_len(&self) -> usize {
        2 * self.n + 2
    }

    pub fn to_flat(&self, out: &mut [T]) {
        let n = self.n;
        out[..n].copy_from_slice(&self.phi[..n]);
        out[n..2 * n].copy_from_slice(&self.dphi[..n]);
        out[2 * n] = self.base[0];
        out[2 * n + 1] = self.base[1];
    }

    pub fn from_flat(n: usize, v: &[T]) -> Self {
        let mut q = Self::zeros(n);
        q.phi[..n].copy_from_slice(&v[..n]);
        q.dphi[..n].copy_from_slice(&v[n..2 * n]);
        q.base = [v[2 * n], v[2 * n + 1]];
        q
    }
}

impl FullState<f64> {
    /// Promote to another scalar (constants).
    pub fn cast<T: Num>(&self) -> FullState<T> {
        let mut q = FullState::<T>::zeros(self.n);
        for i in 0..self.n {
            q.phi[i] = c(self.phi[i]);
            q.dphi[i] = c(self.dphi[i]);
        }
        q.base = [c(self.base[0]), c(self.base[1])];
        q
    }

    /// Joint angles Θ (relative), as in the thesis' q.
    pub fn joint_angles(&self) -> Vec<f64> {
        Chain::joint_angles(&self.phi[..self.n])
    }

    /// Joint rates Θ̇.
    pub fn joint_rates(&self) -> Vec<f64> {
        Chain::joint_angles(&self.dphi[..self.n])
    }
}

/// Which model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    Nip,
    Cgw,
    FiveLink,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Nip => "nip",
            ModelKind::Cgw => "cgw",
            ModelKind::FiveLink => "five-link",
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "nip" => Ok(ModelKind::Nip),
            "cgw" => Ok(ModelKind::Cgw),
            "five-link" | "5-link" | "fivelink" => Ok(ModelKind::FiveLink),
            other => Err(format!(
                "unknown model `{other}` (expected nip, cgw or five-link)"
            )),
        }
    }
}

/// A joint whose part of [`Walker::control_force`] is a position loop on its relative angle θᵢ:
/// τᵢ = −(kp (θᵢ − angle) + kd θ̇ᵢ), the damping on the joint's rate alone. A robot whose
/// actuators close such loops themselves (the thesis' 5-link runs its knees position-controlled,
/// 7.3.1) sends `angle` and `rate` in place of τᵢ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionLoop {
    /// The reference angle, rad.
    pub angle: f64,
    /// The reference's rate of change, rad/s.
    pub rate: f64,
    /// The loop's stiffness, N·m/rad.
    pub kp: f64,
    /// The loop's damping, N·m·s/rad.
    pub kd: f64,
}

/// Per relative joint θᵢ (index i): the position loop the controller runs there, if any.
pub type PositionLoops = [Option<PositionLoop>; MAX_LINKS];

/// A planar walking model: its chain, its section D / D⁻¹, its impact map M with impulses, its
/// continuous controller parameterized by u, and its guard.
pub trait Walker {
    fn kind(&self) -> ModelKind;
    fn chain(&self) -> &Chain;
    fn terrain(&self) -> &Terrain;
    /// Names of the section coordinates x (their number is n_x).
    fn state_names(&self) -> &'static [&'static str];
    /// Names of the once-per-step controls u (their number is n_u).
    fn control_names(&self) -> &'static [&'static str];
    fn nx(&self) -> usize {
        self.state_names().len()
    }
    fn nu(&self) -> usize {
        self.control_names().len()
    }
    /// Index of the joint at the hip.
    fn hip_joint(&self) -> usize;
    /// The controls of the uncontrolled walker (zero gains and impulses).
    fn passive_control(&self) -> Vec<f64> {
        vec![0.0; self.nu()]
    }

    /// D⁻¹: section coordinates to the full pre-impact state (4.5). Errors when x is not a
    /// reachable touchdown configuration (a foothold in a gap, a step longer than the legs).
    fn unproject<T: Num>(&self, x: &[T], q: &mut FullState<T>) -> Result<(), ModelError>;
    /// D: the full pre-impact state to section coordinates (4.5).
    fn project<T: Num>(&self, q: &FullState<T>, u: &[T], x: &mut [T]);
    /// The impact map M(q⁻, u_I) (3.12), (4.1): from the state just before touchdown to the state
    /// just after, relabelled so that the touching foot is the new base.
    fn impact<T: Num>(&self, q: &FullState<T>, u: &[T], out: &mut FullState<T>);
    /// Generalized forces (absolute coordinates, dynamic links) of the continuous controller
    /// (4.2) at time `t` after impact.
    fn control_force<T: Num>(&self, t: f64, phi: &[T], dphi: &[T], u: &[T], out: &mut [T]);

    /// The joints whose torque in [`Walker::control_force`] at time `t` after impact under
    /// controls `u` is a [`PositionLoop`], with the loop's reference then. Default: none.
    fn position_loops(&self, _t: f64, _u: &[f64]) -> PositionLoops {
        [None; MAX_LINKS]
    }

    /// Closed-form Jacobians of [`Walker::control_force`] (row-major k×k, k×k, k×n_u), for
    /// models that provide them; returning `false` makes the caller use dual numbers instead.
    #[allow(clippy::too_many_arguments)]
    fn control_force_jacobian(
        &self,
        _t: f64,
        _phi: &[f64],
        _dphi: &[f64],
        _u: &[f64],
        _dq_dphi: &mut [f64],
        _dq_ddphi: &mut [f64],
        _dq_du: &mut [f64],
    ) -> bool {
        false
    }

    /// The guard φ (4.8): positive while the swing foot is in the air.
    fn guard<T: Num>(&self, q: &FullState<T>, _u: &[T]) -> T {
        let p = self.chain().end_effector(q.base, &q.phi[..q.n]);
        clearance(self.terrain(), p)
    }
    /// Whether a crossing of the guard is a touchdown: the swing foot must be ahead of the stance
    /// foot by the model's minimum step, which rejects the scuffs at the start and in the middle
    /// of a swing.
    fn counts(&self, q: &FullState<f64>, _u: &[f64]) -> bool {
        let p = self.chain().end_effector(q.base, &q.phi[..q.n]);
        p[0] - q.base[0] >= self.min_step()
    }
    /// The shortest step that counts as a touchdown, m.
    fn min_step(&self) -> f64;
    /// A fall at this state: the hip below the ground, or the swing foot sunk into a gap.
    fn fall(&self, t: f64, q: &FullState<f64>) -> Option<Fall> {
        physical_fall(self, t, q)
    }
    /// How far above a gap's lips a planner's walker keeps its swing foot along its whole path,
    /// m ([`Walker::fall_between`]); `None` (the default, and the physics) checks only the
    /// integration points, against the lips themselves.
    fn gap_clearance(&self) -> Option<f64> {
        None
    }

    /// A fall between two consecutive accepted integration points (t0, q0) and (t1, q1), where
    /// [`Walker::fall`] sees only the points: a swing foot that dips into a gap narrower than its
    /// travel over one integration step passes both. With a [`Walker::gap_clearance`] (a
    /// planner's walker), the swing foot's path ([`swing_path_in_gap`]) must stay that far above
    /// the lips of the gaps it passes over; none otherwise (the physics checks every control
    /// tick).
    fn fall_between(
        &self,
        t0: f64,
        q0: &FullState<f64>,
        t1: f64,
        q1: &FullState<f64>,
    ) -> Option<Fall> {
        let margin = self.gap_clearance()?;
        swing_path_in_gap(self.chain(), self.terrain(), margin, (t0, q0), (t1, q1))
    }

    /// Checks on the controls against the post-impact state before the swing starts (the NIP's
    /// foothold must be on solid ground).
    fn check_swing(&self, _q_plus: &FullState<f64>, _u: &[f64]) -> Result<(), ModelError> {
        Ok(())
    }

    /// Total mechanical energy 𝒯 + 𝒰 of a state.
    fn energy(&self, q: &FullState<f64>) -> f64 {
        let ch = self.chain();
        ch.kinetic_energy([0.0; 2], &q.phi[..q.n], &q.dphi[..q.n])
            + ch.potential_energy(q.base, &q.phi[..q.n])
    }
}

/// The falls of the physics: the hip below the ground, or the swing foot sunk into a gap.
pub fn physical_fall<W: Walker + ?Sized>(w: &W, t: f64, q: &FullState<f64>) -> Option<Fall> {
    let hip = w.chain().joint(q.base, &q.phi[..q.n], w.hip_joint());
    if w.terrain().clearance(hip[0], hip[1]) < 0.0 {
        return Some(Fall::HipBelowGround { t });
    }
    let foot = w.chain().end_effector(q.base, &q.phi[..q.n]);
    if let Ground::Gap { lip_z, .. } = w.terrain().ground(foot[0]) {
        if foot[1] < lip_z {
            return Some(Fall::FootInGap { x: foot[0] });
        }
    }
    None
}

/// Points per accepted integration step at which [`swing_path_in_gap`] checks the swing foot's
/// path (a cubic in time through both ends' positions and velocities).
const PATH_SAMPLES: usize = 16;

/// A point of the chain (`at` of the base and the angles) and its velocity at a state: the
/// angles carry their rates as dual parts.
fn point_motion(
    q: &FullState<f64>,
    at: impl Fn([Dual64; 2], &[Dual64]) -> [Dual64; 2],
) -> ([f64; 2], [f64; 2]) {
    let mut phi = [Dual64::from(0.0); MAX_LINKS];
    for (i, p) in phi.iter_mut().enumerate().take(q.n) {
        *p = Dual64::new(q.phi[i], q.dphi[i]);
    }
    let base = [Dual64::from(q.base[0]), Dual64::from(q.base[1])];
    let p = at(base, &phi[..q.n]);
    ([p[0].re, p[1].re], [p[0].eps, p[1].eps])
}

/// Joint `j`'s position and velocity at a state.
pub fn joint_motion(chain: &Chain, q: &FullState<f64>, j: usize) -> ([f64; 2], [f64; 2]) {
    point_motion(q, |base, phi| chain.joint(base, phi, j))
}

/// The swing foot's (the chain's distal end's) position and velocity at a state.
pub fn foot_motion(chain: &Chain, q: &FullState<f64>) -> ([f64; 2], [f64; 2]) {
    point_motion(q, |base, phi| chain.end_effector(base, phi))
}

/// Whether the swing foot's path from (t0, q0) to (t1, q1), two consecutive accepted
/// integration points with the same stance foot, passes less than `margin` above the lips of a
/// gap of `terrain`: the cubic Hermite in time through both ends' foot positions and velocities,
/// at [`PATH_SAMPLES`] points (the end point included), checked only where a gap lies within the
/// step's reach. The planning walkers' [`Walker::fall_between`].
pub fn swing_path_in_gap(
    chain: &Chain,
    terrain: &Terrain,
    margin: f64,
    (t0, q0): (f64, &FullState<f64>),
    (t1, q1): (f64, &FullState<f64>),
) -> Option<Fall> {
    let h = t1 - t0;
    if terrain.gaps.is_empty() || h.is_nan() || h < 0.0 || q0.base != q1.base {
        return None;
    }
    let (p0, v0) = foot_motion(chain, q0);
    let (p1, v1) = foot_motion(chain, q1);
    // the cubic stays within the ends' x range widened by a third of the velocity terms
    let reach = h * (v0[0].abs() + v1[0].abs()) / 3.0;
    let (lo, hi) = (p0[0].min(p1[0]) - reach, p0[0].max(p1[0]) + reach);
    if !terrain.gaps.iter().any(|g| g[0] < hi && g[1] > lo) {
        return None;
    }
    for i in 1..=PATH_SAMPLES {
        let s = i as f64 / PATH_SAMPLES as f64;
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s);
        let (h01, h11) = (-2.0 * s3 + 3.0 * s2, s3 - s2);
        let at = |j: usize| h00 * p0[j] + h10 * h * v0[j] + h01 * p1[j] + h11 * h * v1[j];
        let (x, z) = (at(0), at(1));
        if let Ground::Gap { lip_z, .. } = terrain.ground(x) {
            if z < lip_z + margin {
                return Some(Fall::FootInGap { x });
            }
        }
    }
    None
}

/// Ground height at a (generic) x: the piecewise-linear profile is exact to first order.
pub fn ground_height<T: Num>(terrain: &Terrain, x: T) -> T {
    let x0 = x.value();
    (x - c::<T>(x0)) * terrain.dzdx(x0) + c::<T>(terrain.height(x0))
}

/// Vertical clearance of a point above the ground; a large positive value over a gap.
pub fn clearance<T: Num>(terrain: &Terrain, p: [T; 2]) -> T {
    match terrain.ground(p[0].value()) {
        Ground::Solid { .. } => p[1] - ground_height(terrain, p[0]),
        Ground::Gap { .. } => c(GAP_CLEARANCE),
    }
}

/// The guard's value over a gap (the foot has nothing to land on).
pub const GAP_CLEARANCE: f64 = 10.0;

/// A point on solid ground at `x`, or an error naming the gap.
pub fn foothold<T: Num>(terrain: &Terrain, x: T) -> Result<[T; 2], ModelError> {
    match terrain.ground(x.value()) {
        Ground::Solid { .. } => Ok([x, ground_height(terrain, x)]),
        Ground::Gap { x0, x1, .. } => Err(ModelError::Infeasible(format!(
            "foothold x = {:.4} m lies in the gap [{x0}, {x1}]",
            x.value()
        ))),
    }
}

/// D⁻¹ for a walker with two straight legs of length `leg` (NIP, CGW): the stance foot at
/// x[0], the touching foot `x[1]` ahead, both on the terrain, the hip above both. Fills the
/// angles and base of `q` (two links); the caller sets the rates.
pub fn straight_legs<T: Num>(
    terrain: &Terrain,
    x: &[T],
    leg: f64,
    q: &mut FullState<T>,
) -> Result<(), ModelError> {
    let l = c::<T>(leg);
    if x[1].value() <= 0.0 {
        return Err(ModelError::Infeasible(format!(
            "step {} m is not forward",
            x[1].value()
        )));
    }
    let s0 = foothold(terrain, x[0])?;
    let f = foothold(terrain, x[0] + x[1])?;
    let hip = hip_from_feet(s0, l, f, l).ok_or_else(|| {
        ModelError::Infeasible(format!(
            "step {:.3} m is longer than two legs of {leg:.3} m reach",
            x[1].value()
        ))
    })?;
    q.n = 2;
    q.base = s0;
    q.phi[0] = direction_angle([hip[0] - s0[0], hip[1] - s0[1]]);
    let phi2 = direction_angle([f[0] - hip[0], f[1] - hip[1]]);
    q.phi[1] = q.phi[0] + crate::ad::wrap(phi2 - q.phi[0]);
    Ok(())
}

/// Direction angle of a vector: the φ with e(φ) ∥ v.
pub fn direction_angle<T: Num>(v: [T; 2]) -> T {
    (-v[0]).atan2(v[1])
}

/// The upper intersection of the circles |p - p0| = r0 and |p - p1| = r1 (the hip above two
/// feet), or `None` when they do not meet.
pub fn hip_from_feet<T: Num>(p0: [T; 2], r0: T, p1: [T; 2], r1: T) -> Option<[T; 2]> {
    let d = [p1[0] - p0[0], p1[1] - p0[1]];
    let dist2 = d[0] * d[0] + d[1] * d[1];
    let dist = dist2.sqrt();
    if dist.value() <= 0.0 {
        return None;
    }
    // distance from p0 along d to the chord, and half-chord height
    let a = (r0 * r0 - r1 * r1 + dist2) / (dist * 2.0);
    let h2 = r0 * r0 - a * a;
    if h2.value() <= 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let ex = [d[0] / dist, d[1] / dist];
    // the perpendicular pointing up
    let mut n = [-ex[1], ex[0]];
    if n[1].value() < 0.0 {
        n = [-n[0], -n[1]];
    }
    Some([p0[0] + ex[0] * a + n[0] * h, p0[1] + ex[1] * a + n[1] * h])
}

/// Rigid, plastic touchdown of the chain's distal end with the stance foot released (3.8)-(3.10):
/// the post-impact link rates in the *old* labelling, from conservation of the angular momentum
/// of every sub-chain about its proximal joint with the new foot as the pivot. Equivalently
/// Zᵀ M_e Z φ̇⁺ = Zᵀ M_e v⁻ with Z spanning the motions that keep the new foot still.
pub fn plastic_touchdown<T: Num>(chain: &Chain, q: &FullState<T>, out: &mut [T]) {
    let s = q.n;
    let n = s + 2;
    let mut me = [c::<T>(0.0); (MAX_LINKS + 2) * (MAX_LINKS + 2)];
    chain.floating_mass_matrix(&q.phi[..s], &mut me[..n * n]);
    // Z = [I; -J_ee]; J_ee column b = a_b e'(φ_b)
    let mut z = [c::<T>(0.0); (MAX_LINKS + 2) * MAX_LINKS];
    for b in 0..s {
        z[b * s + b] = c(1.0);
        let a = chain.links()[b].a;
        z[s * s + b] = q.phi[b].cos() * a; // -(-cos φ) a
        z[(s + 1) * s + b] = q.phi[b].sin() * a; // -(-sin φ) a
    }
    // MZ = M_e Z  (n×s)
    let mut mz = [c::<T>(0.0); (MAX_LINKS + 2) * MAX_LINKS];
    for i in 0..n {
        for j in 0..s {
            let mut v = c::<T>(0.0);
            for k in 0..n {
                v += me[i * n + k] * z[k * s + j];
            }
            mz[i * s + j] = v;
        }
    }
    let mut a = [c::<T>(0.0); MAX_LINKS * MAX_LINKS];
    let mut rhs = [c::<T>(0.0); MAX_LINKS];
    for i in 0..s {
        for j in 0..s {
            let mut v = c::<T>(0.0);
            for k in 0..n {
                v += z[k * s + i] * mz[k * s + j];
            }
            a[i * s + j] = v;
        }
        // (Zᵀ M_e v⁻)_i with v⁻ = [φ̇⁻, 0, 0]
        let mut v = c::<T>(0.0);
        for k in 0..n {
            let mut mv = c::<T>(0.0);
            for j in 0..s {
                mv += me[k * n + j] * q.dphi[j];
            }
            v += z[k * s + i] * mv;
        }
        rhs[i] = v;
    }
    let ok = solve_dense(&mut a[..s * s], &mut rhs[..s], s);
    debug_assert!(ok, "plastic_touchdown: singular Zᵀ M Z");
    out[..s].copy_from_slice(&rhs[..s]);
}

/// An impulse `impulse` (N s, world frame) at the chain's distal end with the base pinned:
/// φ̇ += M_abs⁻¹ J_eeᵀ ι.
pub fn distal_impulse<T: Num>(chain: &Chain, phi: &[T], dphi: &mut [T], impulse: [T; 2]) {
    let s = phi.len();
    let mut m = [c::<T>(0.0); (MAX_LINKS + 2) * (MAX_LINKS + 2)];
    chain.floating_mass_matrix(phi, &mut m[..(s + 2) * (s + 2)]);
    let mut a = [c::<T>(0.0); MAX_LINKS * MAX_LINKS];
    for i in 0..s {
        for j in 0..s {
            a[i * s + j] = m[i * (s + 2) + j];
        }
    }
    let mut rhs = [c::<T>(0.0); MAX_LINKS];
    for b in 0..s {
        let la = chain.links()[b].a;
        // J_ee column b = a_b [-cos φ_b, -sin φ_b]
        rhs[b] = (-(phi[b].cos()) * impulse[0] - phi[b].sin() * impulse[1]) * la;
    }
    let ok = solve_dense(&mut a[..s * s], &mut rhs[..s], s);
    debug_assert!(ok, "distal_impulse: singular M");
    for b in 0..s {
        dphi[b] += rhs[b];
    }
}

/// Unit vector from a foot to the hip, the direction a toe push acts on the robot.
pub fn push_direction<T: Num>(foot: [T; 2], hip: [T; 2]) -> [T; 2] {
    let d = [hip[0] - foot[0], hip[1] - foot[1]];
    let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
    [d[0] / n, d[1] / n]
}

/// Angular momentum of a pinned-chain state about a point (the base velocity is zero).
pub fn angular_momentum_about<T: Num>(chain: &Chain, q: &FullState<T>, p: [T; 2]) -> T {
    chain.angular_momentum(q.base, [c(0.0); 2], &q.phi[..q.n], &q.dphi[..q.n], p)
}

/// Check that a control vector and a section vector are finite and of the right length.
pub fn check_inputs<W: Walker + ?Sized>(w: &W, x: &[f64], u: &[f64]) -> Result<(), ModelError> {
    if x.len() != w.nx() {
        return Err(ModelError::Dimension {
            what: "section state x",
            got: x.len(),
            expected: w.nx(),
        });
    }
    if u.len() != w.nu() {
        return Err(ModelError::Dimension {
            what: "control u",
            got: u.len(),
            expected: w.nu(),
        });
    }
    crate::check_finite("section state", w.state_names(), x)?;
    crate::check_finite("control", w.control_names(), u)
}

/// r × v for plain arrays (re-exported for the models).
pub fn cross2<T: Num>(r: [T; 2], v: [T; 2]) -> T {
    cross(r, v)
}

/// Any of the three models, for code that picks one at run time.
#[derive(Debug, Clone)]
pub enum AnyWalker {
    Nip(InvertedPendulum),
    Cgw(CompassGait),
    FiveLink(FiveLink),
}

macro_rules! delegate {
    ($self:ident, $w:ident => $e:expr) => {
        match $self {
            AnyWalker::Nip($w) => $e,
            AnyWalker::Cgw($w) => $e,
            AnyWalker::FiveLink($w) => $e,
        }
    };
}

impl AnyWalker {
    /// The model of this kind with the thesis' parameters on `terrain`.
    pub fn new(kind: ModelKind, terrain: Terrain) -> Result<AnyWalker, ModelError> {
        Ok(match kind {
            ModelKind::Nip => AnyWalker::Nip(InvertedPendulum::thesis(terrain)?),
            ModelKind::Cgw => AnyWalker::Cgw(CompassGait::thesis(terrain)?),
            ModelKind::FiveLink => AnyWalker::FiveLink(FiveLink::thesis(terrain)?),
        })
    }
}

impl AnyWalker {
    /// The walker a planner plans with: the CGW with its stall and graze margins
    /// ([`cgw::PLANNING_MIN_HIP_SPEED_M_S`]) and both with their swing foot's path kept clear of
    /// gaps ([`cgw::PLANNING_GAP_CLEARANCE_M`], [`five_link::PLANNING_GAP_CLEARANCE_M`]) when
    /// `on`, the physical walker otherwise. The NIP is unchanged.
    pub fn with_planning_margins(&self, on: bool) -> AnyWalker {
        match self {
            AnyWalker::Cgw(w) => AnyWalker::Cgw(
                w.clone()
                    .with_min_hip_speed(on.then_some(cgw::PLANNING_MIN_HIP_SPEED_M_S))
                    .with_gap_clearance(on.then_some(cgw::PLANNING_GAP_CLEARANCE_M)),
            ),
            // the 5-link's stall and short-step margins (`FiveLink::with_min_hip_speed`): in
            // lockstep they took issue 11's campaign from 97 to 100 crossings; in real time
            // from 94 to 91 until the seeder's searches got a time limit, then to 95
            // (BENCHMARKS.md, stops 26 and 27)
            AnyWalker::FiveLink(w) => AnyWalker::FiveLink(
                w.clone()
                    .with_min_hip_speed(on.then_some(five_link::PLANNING_MIN_HIP_SPEED_M_S))
                    .with_gap_clearance(on.then_some(five_link::PLANNING_GAP_CLEARANCE_M)),
            ),
            other => other.clone(),
        }
    }

    /// The physical walker with one planning margin only: its swing foot's path kept
    /// `clearance` above the lips of the gaps it passes over (without the stall margins and the
    /// CGW's graze and short-step margins). The NIP is unchanged.
    pub fn with_gap_clearance_only(&self, clearance: f64) -> AnyWalker {
        match self {
            AnyWalker::Cgw(w) => AnyWalker::Cgw(
                w.clone()
                    .with_min_hip_speed(None)
                    .with_gap_clearance(Some(clearance)),
            ),
            AnyWalker::FiveLink(w) => AnyWalker::FiveLink(
                w.clone()
                    .with_min_hip_speed(None)
                    .with_gap_clearance(Some(clearance)),
            ),
            other => other.clone(),
        }
    }

    /// The joints' actuators (the 5-link's, when it has them; `None`: unlimited).
    pub fn actuators(&self) -> Option<crate::actuator::FiveLinkActuators> {
        match self {
            AnyWalker::FiveLink(w) => w.actuators,
            _ => None,
        }
    }

    /// The generalized force `force` (absolute coordinates) as the joints' actuators can give
    /// it at link rates `dphi`: each joint torque clamped to its envelope (unchanged without
    /// actuators); returns how many joints were clamped.
    pub fn clamp_to_actuators(&self, force: &mut [f64], dphi: &[f64]) -> usize {
        let Some(act) = self.actuators() else {
            return 0;
        };
        let k = force.len();
        let mut tau = [0.0; MAX_LINKS];
        let mut rate = [0.0; MAX_LINKS];
        crate::Chain::joint_torques_of(force, &mut tau);
        for j in 1..k {
            rate[j] = dphi[j] - dphi[j - 1];
        }
        let n = act.clamp_joint_torques(&mut tau[..k], &rate[..k]);
        if n > 0 {
            force.iter_mut().for_each(|v| *v = 0.0);
            crate::Chain::add_joint_torques(&tau[..k], force);
        }
        n
    }

    /// The same walker (parameters, controller, reference gait) on another terrain.
    pub fn on(&self, terrain: Terrain) -> AnyWalker {
        match self {
            AnyWalker::Nip(w) => AnyWalker::Nip(InvertedPendulum {
                terrain,
                ..w.clone()
            }),
            AnyWalker::Cgw(w) => AnyWalker::Cgw(w.on(terrain)),
            AnyWalker::FiveLink(w) => AnyWalker::FiveLink(FiveLink {
                terrain,
                ..w.clone()
            }),
        }
    }
}

impl Walker for AnyWalker {
    fn kind(&self) -> ModelKind {
        delegate!(self, w => w.kind())
    }
    fn chain(&self) -> &Chain {
        delegate!(self, w => w.chain())
    }
    fn terrain(&self) -> &Terrain {
        delegate!(self, w => w.terrain())
    }
    fn state_names(&self) -> &'static [&'static str] {
        delegate!(self, w => w.state_names())
    }
    fn control_names(&self) -> &'static [&'static str] {
        delegate!(self, w => w.control_names())
    }
    fn hip_joint(&self) -> usize {
        delegate!(self, w => w.hip_joint())
    }
    fn passive_control(&self) -> Vec<f64> {
        delegate!(self, w => w.passive_control())
    }
    fn unproject<T: Num>(&self, x: &[T], q: &mut FullState<T>) -> Result<(), ModelError> {
        delegate!(self, w => w.unproject(x, q))
    }
    fn project<T: Num>(&self, q: &FullState<T>, u: &[T], x: &mut [T]) {
        delegate!(self, w => w.project(q, u, x))
    }
    fn impact<T: Num>(&self, q: &FullState<T>, u: &[T], out: &mut FullState<T>) {
        delegate!(self, w => w.impact(q, u, out))
    }
    fn control_force<T: Num>(&self, t: f64, phi: &[T], dphi: &[T], u: &[T], out: &mut [T]) {
        delegate!(self, w => w.control_force(t, phi, dphi, u, out))
    }
    fn guard<T: Num>(&self, q: &FullState<T>, u: &[T]) -> T {
        delegate!(self, w => w.guard(q, u))
    }
    fn position_loops(&self, t: f64, u: &[f64]) -> PositionLoops {
        delegate!(self, w => w.position_loops(t, u))
    }
    fn control_force_jacobian(
        &self,
        t: f64,
        phi: &[f64],
        dphi: &[f64],
        u: &[f64],
        dq_dphi: &mut [f64],
        dq_ddphi: &mut [f64],
        dq_du: &mut [f64],
    ) -> bool {
        delegate!(self, w => w.control_force_jacobian(t, phi, dphi, u, dq_dphi, dq_ddphi, dq_du))
    }
    fn counts(&self, q: &FullState<f64>, u: &[f64]) -> bool {
        delegate!(self, w => w.counts(q, u))
    }
    fn min_step(&self) -> f64 {
        delegate!(self, w => w.min_step())
    }
    fn fall(&self, t: f64, q: &FullState<f64>) -> Option<Fall> {
        delegate!(self, w => w.fall(t, q))
    }
    fn gap_clearance(&self) -> Option<f64> {
        delegate!(self, w => w.gap_clearance())
    }
    fn fall_between(
        &self,
        t0: f64,
        q0: &FullState<f64>,
        t1: f64,
        q1: &FullState<f64>,
    ) -> Option<Fall> {
        delegate!(self, w => w.fall_between(t0, q0, t1, q1))
    }
    fn check_swing(&self, q_plus: &FullState<f64>, u: &[f64]) -> Result<(), ModelError> {
        delegate!(self, w => w.check_swing(q_plus, u))
    }
    fn energy(&self, q: &FullState<f64>) -> f64 {
        delegate!(self, w => w.energy(q))
    }
}
