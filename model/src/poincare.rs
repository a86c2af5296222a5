//! The once-per-step Poincaré map x[n+1] = P(x[n], u[n]) (4.6), (4.7) and its Jacobians
//! A = ∂P/∂x, B = ∂P/∂u (4.10), (4.11).
//!
//! One evaluation walks the chain of Fig 4.2: D⁻¹ rebuilds the pre-impact state from the section,
//! the impact map M applies the collision and the impulses u_I, the swing phase is integrated
//! under the controller u_K until the guard φ = 0, and D projects back onto the section.
//!
//! Analytic Jacobians (App. B.3) come from the same single integration: the sensitivities
//! ∂q/∂x and ∂q/∂u ride along with the state (B.10), (B.11) from the initial conditions
//! (∂M/∂q)(∂D⁻¹/∂x) and ∂M/∂u; at touchdown the impact-time gradient
//! ξ = -(∂φ/∂q f)⁻¹ ∂φ/∂q (B.12) gives ∂t_c/∂x, ∂t_c/∂u (B.13), and
//! A = ∂D/∂q [f ∂t_c/∂x + ∂q/∂x], B = ∂D/∂q [f ∂t_c/∂u + ∂q/∂u] + ∂D/∂u (B.14), (B.15).
//! The section here sits just before touchdown, so ∂M/∂q enters through the initial conditions
//! rather than in front of the bracket as in (B.14). The Jacobians of the algebraic maps D, D⁻¹,
//! M and φ are exact (dual numbers, see [`crate::ad`]); those of the dynamics are closed-form.
//!
//! Forward and central differences of P are available for comparison; they use the same
//! integrator, tolerances and event location.

use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::ad::{jacobian, Num};
use crate::chain::ChainData;
use crate::integrate::{Dopri, Ending, OdeSystem, Stats, Tolerances};
use crate::models::{check_inputs, FullState, Walker};
use crate::{Fall, ModelError, MAX_LINKS};

impl StepData {
    /// [A | B] of the last evaluation with Jacobians, as one n_x × (n_x + n_u) matrix.
    pub fn ab(&self) -> DMatrix<f64> {
        let nx = self.nx;
        DMatrix::from_fn(nx, nx + self.nu, |i, j| {
            if j < nx {
                self.a[(i, j)]
            } else {
                self.b[(i, j - nx)]
            }
        })
    }
}

/// A callback that observes a swing: called with every accepted point (t, q, φ̈).
pub type StepObserver<'r> = &'r mut dyn FnMut(f64, &FullState<f64>, &[f64]);

/// How to compute A and B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JacobianMethod {
    /// Forward sensitivities and the impact-time gradient (App. B).
    Analytic,
    /// (P(x + h e_j) - P(x)) / h.
    Forward,
    /// (P(x + h e_j) - P(x - h e_j)) / 2h.
    Central,
}

impl std::str::FromStr for JacobianMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "analytic" => Ok(Self::Analytic),
            "forward" => Ok(Self::Forward),
            "central" => Ok(Self::Central),
            o => Err(format!(
                "unknown Jacobian method `{o}` (expected analytic, forward or central)"
            )),
        }
    }
}

/// Settings of one evaluation of P.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    pub tol: Tolerances,
    /// Finite-difference step relative to max(1, |v_j|).
    pub fd_step: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol: Tolerances::default(),
            fd_step: 1e-6,
        }
    }
}

/// What one step of P produced (a view into [`StepData`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Swing duration t_c, s.
    pub t_c: f64,
    /// Integrator statistics of the nominal rollout.
    pub stats: Stats,
}

/// Scratch and results of evaluating P for one model. Create once per model with
/// [`StepData::new`]; evaluating P then allocates nothing.
#[derive(Debug, Clone)]
pub struct StepData {
    nx: usize,
    nu: usize,
    n: usize,
    k: usize,
    dopri: Dopri,
    chain: ChainData,
    z: Vec<f64>,
    qsens: Vec<f64>,
    jd: Vec<f64>,
    jm: Vec<f64>,
    jv: Vec<f64>,
    jg: Vec<f64>,
    flow: FlowScratch,
    fd_x: Vec<f64>,
    fd_u: Vec<f64>,
    fd_plus: Vec<f64>,
    fd_nominal: Vec<f64>,
    /// P(x, u).
    pub x_next: Vec<f64>,
    /// A = ∂P/∂x (n_x × n_x), valid after a call with Jacobians.
    pub a: DMatrix<f64>,
    /// B = ∂P/∂u (n_x × n_u), valid after a call with Jacobians.
    pub b: DMatrix<f64>,
    /// ∂t_c/∂x and ∂t_c/∂u (analytic only).
    pub dtc: Vec<f64>,
    /// The pre-impact state rebuilt from x, D⁻¹(x).
    pub q_minus: FullState<f64>,
    /// The post-impact state M(D⁻¹(x), u).
    pub q_plus: FullState<f64>,
    /// The state at the next touchdown.
    pub q_end: FullState<f64>,
    /// Swing duration, s.
    pub t_c: f64,
    pub stats: Stats,
}

#[derive(Debug, Clone)]
struct FlowScratch {
    q_force: Vec<f64>,
    ddphi: Vec<f64>,
    dq_dphi: Vec<f64>,
    dq_ddphi: Vec<f64>,
    dq_du: Vec<f64>,
    j_phi: Vec<f64>,
    j_dphi: Vec<f64>,
}

impl StepData {
    pub fn new<W: Walker>(w: &W) -> StepData {
        let (nx, nu) = (w.nx(), w.nu());
        let n = w.chain().dof();
        let k = w.chain().dynamic_dof();
        let np = nx + nu;
        let nq = 2 * n + 2;
        let dim = 2 * k * (1 + np);
        StepData {
            nx,
            nu,
            n,
            k,
            dopri: Dopri::new(dim),
            chain: w.chain().create_data(),
            z: vec![0.0; dim],
            qsens: vec![0.0; nq * np],
            jd: vec![0.0; nq * nx],
            jm: vec![0.0; nq * (nq + nu)],
            jv: vec![0.0; nx * (nq + nu)],
            jg: vec![0.0; nq + nu],
            flow: FlowScratch {
                q_force: vec![0.0; k],
                ddphi: vec![0.0; k],
                dq_dphi: vec![0.0; k * k],
                dq_ddphi: vec![0.0; k * k],
                dq_du: vec![0.0; k * nu],
                j_phi: vec![0.0; k * k],
                j_dphi: vec![0.0; k * k],
            },
            fd_x: vec![0.0; nx],
            fd_u: vec![0.0; nu],
            fd_plus: vec![0.0; nx],
            fd_nominal: vec![0.0; nx],
            x_next: vec![0.0; nx],
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            dtc: vec![0.0; np],
            q_minus: FullState::zeros(n),
            q_plus: FullState::zeros(n),
            q_end: FullState::zeros(n),
            t_c: 0.0,
            stats: Stats::default(),
        }
    }
}

/// The swing phase as an ODE, with or without sensitivities.
struct Flow<'a, 'r, W: Walker> {
    w: &'a W,
    chain: &'a mut ChainData,
    s: &'a mut FlowScratch,
    u: &'a [f64],
    template: FullState<f64>,
    k: usize,
    nx: usize,
    np: usize,
    sens: bool,
    observer: Option<StepObserver<'r>>,
    /// The last accepted point (t, q) the fall checks saw ([`Walker::fall_between`]).
    last: (f64, FullState<f64>),
}

impl<W: Walker> Flow<'_, '_, W> {
    fn state(&self, y: &[f64]) -> FullState<f64> {
        let mut q = self.template;
        q.phi[..self.k].copy_from_slice(&y[..self.k]);
        q.dphi[..self.k].copy_from_slice(&y[self.k..2 * self.k]);
        q
    }

    /// ∂Q/∂φ, ∂Q/∂φ̇, ∂Q/∂u of the controller by dual numbers, one direction at a time.
    fn force_jacobians(&mut self, t: f64, phi: &[f64], dphi: &[f64]) {
        let (k, nu) = (self.k, self.u.len());
        let s = &mut *self.s;
        if self.w.control_force_jacobian(
            t,
            phi,
            dphi,
            self.u,
            &mut s.dq_dphi,
            &mut s.dq_ddphi,
            &mut s.dq_du,
        ) {
            return;
        }
        if 2 * k + nu <= crate::ad::MANY {
            // all directions in one evaluation
            use crate::ad::DualMany;
            use nalgebra_dual::{Const, U1};
            let mut pd = [DualMany::from(0.0); MAX_LINKS];
            let mut vd = [DualMany::from(0.0); MAX_LINKS];
            let mut ud = [DualMany::from(0.0); crate::ad::MAX_AD];
            let mut out = [DualMany::from(0.0); MAX_LINKS];
            for i in 0..k {
                pd[i] = DualMany::from(phi[i]).derivative(i);
                vd[i] = DualMany::from(dphi[i]).derivative(k + i);
            }
            for j in 0..nu {
                ud[j] = DualMany::from(self.u[j]).derivative(2 * k + j);
            }
            self.w
                .control_force(t, &pd[..k], &vd[..k], &ud[..nu], &mut out[..k]);
            for b in 0..k {
                let d = out[b].eps.unwrap_generic(Const::<{ crate::ad::MANY }>, U1);
                for i in 0..k {
                    s.dq_dphi[b * k + i] = d[i];
                    s.dq_ddphi[b * k + i] = d[k + i];
                }
                for j in 0..nu {
                    s.dq_du[b * nu + j] = d[2 * k + j];
                }
            }
            return;
        }
        let mut pd = [Dual64::from(0.0); MAX_LINKS];
        let mut vd = [Dual64::from(0.0); MAX_LINKS];
        let mut ud = [Dual64::from(0.0); crate::ad::MAX_AD];
        let mut out = [Dual64::from(0.0); MAX_LINKS];
        for dir in 0..2 * k + nu {
            for i in 0..k {
                pd[i] = Dual64::new(phi[i], if dir == i { 1.0 } else { 0.0 });
                vd[i] = Dual64::new(dphi[i], if dir == k + i { 1.0 } else { 0.0 });
            }
            for j in 0..nu {
                ud[j] = Dual64::new(self.u[j], if dir == 2 * k + j { 1.0 } else { 0.0 });
            }
            self.w
                .control_force(t, &pd[..k], &vd[..k], &ud[..nu], &mut out[..k]);
            for b in 0..k {
                let d = out[b].eps;
                if dir < k {
                    self.s.dq_dphi[b * k + dir] = d;
                } else if dir < 2 * k {
                    self.s.dq_ddphi[b * k + dir - k] = d;
                } else {
                    self.s.dq_du[b * nu + dir - 2 * k] = d;
                }
            }
        }
    }
}

impl<W: Walker> OdeSystem for Flow<'_, '_, W> {
    fn dim(&self) -> usize {
        2 * self.k * if self.sens { 1 + self.np } else { 1 }
    }
    fn n_err(&self) -> usize {
        2 * self.k
    }
    fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) {
        let k = self.k;
        let (phi, dphi) = (&z[..k], &z[k..2 * k]);
        self.w
            .control_force(t, phi, dphi, self.u, &mut self.s.q_force);
        let chain = self.w.chain();
        chain.forward_dynamics(self.chain, phi, dphi, &self.s.q_force, &mut self.s.ddphi);
        dz[..k].copy_from_slice(dphi);
        dz[k..2 * k].copy_from_slice(&self.s.ddphi);
        if !self.sens {
            return;
        }
        self.force_jacobians(t, phi, dphi);
        let s = &mut *self.s;
        chain.acceleration_jacobian(
            self.chain,
            dphi,
            &s.ddphi,
            &s.dq_dphi,
            &s.dq_ddphi,
            &mut s.j_phi,
            &mut s.j_dphi,
        );
        let nu = self.u.len();
        // Ju = M⁻¹ ∂Q/∂u, all columns at once (in place in dq_du)
        chain.solve_mass_rows(self.chain, &mut s.dq_du[..k * nu], nu);
        // (B.10), (B.11), with the sizes that occur known at compile time
        let (jp, jv, ju) = (&s.j_phi[..k * k], &s.j_dphi[..k * k], &s.dq_du[..k * nu]);
        let (nx, np) = (self.nx, self.np);
        match k {
            2 => sensitivity_rates(2, jp, jv, ju, nu, nx, np, z, dz),
            5 => sensitivity_rates(5, jp, jv, ju, nu, nx, np, z, dz),
            _ => sensitivity_rates(k, jp, jv, ju, nu, nx, np, z, dz),
        }
    }
    fn guard(&mut self, _t: f64, y: &[f64]) -> f64 {
        let q = self.state(y);
        self.w.guard(&q, self.u)
    }
    fn guard_rate(&mut self, _t: f64, y: &[f64], dy: &[f64]) -> f64 {
        let q = self.state(y);
        let mut qd = q.cast::<Dual64>();
        for i in 0..self.k {
            qd.phi[i].eps = dy[i];
            qd.dphi[i].eps = dy[self.k + i];
        }
        let mut ud = [Dual64::from(0.0); crate::ad::MAX_AD];
        for (j, v) in self.u.iter().enumerate() {
            ud[j] = Dual64::from(*v);
        }
        self.w.guard(&qd, &ud[..self.u.len()]).eps
    }
    fn counts(&mut self, _t: f64, y: &[f64]) -> bool {
        let q = self.state(y);
        self.w.counts(&q, self.u)
    }
    fn fall(&mut self, t: f64, y: &[f64]) -> Option<Fall> {
        let q = self.state(y);
        let (t0, q0) = std::mem::replace(&mut self.last, (t, q));
        self.w
            .fall(t, &q)
            .or_else(|| self.w.fall_between(t0, &q0, t, &q))
    }
    fn observe(&mut self, t: f64, z: &[f64]) {
        if self.observer.is_some() {
            let q = self.state(z);
            let mut dz = vec![0.0; 2 * self.k];
            let sens = std::mem::replace(&mut self.sens, false);
            self.rhs(t, &z[..2 * self.k], &mut dz);
            self.sens = sens;
            if let Some(r) = self.observer.as_mut() {
                r(t, &q, &dz[self.k..]);
            }
        }
    }
}

/// The sensitivities' rates (B.10), (B.11): for each parameter p, d/dt [y_φ; y_φ̇] =
/// [y_φ̇; J_φ y_φ + J_φ̇ y_φ̇ (+ M⁻¹ ∂Q/∂u_p for a control)], `k` links, `np` parameters of
/// which the first `nx` are the initial state's. Inlined into each size's call so that `k` is
/// a constant there; every size does the same operations in the same order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sensitivity_rates(
    k: usize,
    j_phi: &[f64],
    j_dphi: &[f64],
    dq_du: &[f64],
    nu: usize,
    nx: usize,
    np: usize,
    z: &[f64],
    dz: &mut [f64],
) {
    let (j_phi, j_dphi) = (&j_phi[..k * k], &j_dphi[..k * k]);
    for p in 0..np {
        let off = 2 * k * (1 + p);
        let y = &z[off..off + 2 * k];
        let (yp, yv) = (&y[..k], &y[k..]);
        let d = &mut dz[off..off + 2 * k];
        d[..k].copy_from_slice(yv);
        for b in 0..k {
            let mut acc = if p >= nx { dq_du[b * nu + p - nx] } else { 0.0 };
            let (rp, rv) = (&j_phi[b * k..b * k + k], &j_dphi[b * k..b * k + k]);
            for cc in 0..k {
                acc += rp[cc] * yp[cc] + rv[cc] * yv[cc];
            }
            d[k + b] = acc;
        }
    }
}

/// Evaluate P(x, u), and A, B if `jac` asks for them. Results are in `data`.
///
/// ```
/// use footfall_model::gait::starting_gait;
/// use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
///
/// // the passive compass gait walker on a 3° slope
/// let s = Settings::default();
/// let (walker, gait) = starting_gait(footfall_model::ModelKind::Cgw, 0.0524, &s).unwrap();
/// let mut data = StepData::new(&walker);
/// step(&walker, &mut data, &gait.x, &gait.u, Some(JacobianMethod::Analytic), &s).unwrap();
/// // one step along: the same state, a step length further
/// assert!((data.x_next[1] - gait.x[1]).abs() < 1e-8);
/// assert_eq!(data.a.shape(), (4, 4));
/// ```
pub fn step<W: Walker>(
    w: &W,
    data: &mut StepData,
    x: &[f64],
    u: &[f64],
    jac: Option<JacobianMethod>,
    settings: &Settings,
) -> Result<StepOutcome, ModelError> {
    check_inputs(w, x, u)?;
    match jac {
        None => rollout(w, data, x, u, false, &settings.tol, None)?,
        Some(JacobianMethod::Analytic) => rollout(w, data, x, u, true, &settings.tol, None)?,
        Some(m) => finite_differences(w, data, x, u, m, settings)?,
    }
    Ok(StepOutcome {
        t_c: data.t_c,
        stats: data.stats,
    })
}

/// Integrate one step, calling `observe` with every accepted point: (t, q, φ̈).
pub fn trajectory<W: Walker>(
    w: &W,
    x: &[f64],
    u: &[f64],
    tol: &Tolerances,
    observe: StepObserver<'_>,
) -> Result<StepData, ModelError> {
    check_inputs(w, x, u)?;
    let mut data = StepData::new(w);
    rollout(w, &mut data, x, u, false, tol, Some(observe))?;
    Ok(data)
}

fn finite_differences<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
    method: JacobianMethod,
    settings: &Settings,
) -> Result<(), ModelError> {
    let (nx, nu) = (d.nx, d.nu);
    let central = method == JacobianMethod::Central;
    // P(x, u) itself, kept to be restored after the perturbed rollouts reuse the buffers
    rollout(w, d, x, u, false, &settings.tol, None)?;
    let nominal = (d.q_minus, d.q_plus, d.q_end, d.t_c, d.stats);
    d.fd_nominal.copy_from_slice(&d.x_next);
    for j in 0..nx + nu {
        let v = if j < nx { x[j] } else { u[j - nx] };
        let h = settings.fd_step * v.abs().max(1.0);
        perturbed(w, d, x, u, j, h, settings)?;
        d.fd_plus.copy_from_slice(&d.x_next);
        let scale = if central {
            perturbed(w, d, x, u, j, -h, settings)?;
            2.0 * h
        } else {
            d.x_next.copy_from_slice(&d.fd_nominal);
            h
        };
        for i in 0..nx {
            let g = (d.fd_plus[i] - d.x_next[i]) / scale;
            if j < nx {
                d.a[(i, j)] = g;
            } else {
                d.b[(i, j - nx)] = g;
            }
        }
    }
    d.x_next.copy_from_slice(&d.fd_nominal);
    (d.q_minus, d.q_plus, d.q_end, d.t_c, d.stats) = nominal;
    Ok(())
}

/// P with input `j` of [x; u] moved by `delta`, into `d.x_next`.
fn perturbed<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
    j: usize,
    delta: f64,
    settings: &Settings,
) -> Result<(), ModelError> {
    let nx = d.nx;
    let mut fd_x = std::mem::take(&mut d.fd_x);
    let mut fd_u = std::mem::take(&mut d.fd_u);
    fd_x.copy_from_slice(x);
    fd_u.copy_from_slice(u);
    if j < nx {
        fd_x[j] += delta;
    } else {
        fd_u[j - nx] += delta;
    }
    let r = rollout(w, d, &fd_x, &fd_u, false, &settings.tol, None);
    d.fd_x = fd_x;
    d.fd_u = fd_u;
    r
}

fn rollout<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
    sens: bool,
    tol: &Tolerances,
    observer: Option<StepObserver<'_>>,
) -> Result<(), ModelError> {
    let (nx, nu, n, k) = (d.nx, d.nu, d.n, d.k);
    let np = nx + nu;
    let nq = 2 * n + 2;
    // D⁻¹ and M
    let mut q_minus = FullState::<f64>::zeros(n);
    w.unproject(x, &mut q_minus)?;
    let mut q_plus = FullState::<f64>::zeros(n);
    w.impact(&q_minus, u, &mut q_plus);
    check_state("post-impact state", &q_plus)?;
    w.check_swing(&q_plus, u)?;
    d.q_minus = q_minus;
    d.q_plus = q_plus;
    let dim = 2 * k * if sens { 1 + np } else { 1 };
    let z = &mut d.z[..dim];
    z[..k].copy_from_slice(&q_plus.phi[..k]);
    z[k..2 * k].copy_from_slice(&q_plus.dphi[..k]);
    if sens {
        initial_sensitivities(w, d, x, u)?;
        let z = &mut d.z[..dim];
        for p in 0..np {
            let off = 2 * k * (1 + p);
            for i in 0..k {
                z[off + i] = d.qsens[i * np + p];
                z[off + k + i] = d.qsens[(n + i) * np + p];
            }
        }
    }
    let mut flow = Flow {
        w,
        chain: &mut d.chain,
        s: &mut d.flow,
        u,
        template: q_plus,
        k,
        nx,
        np,
        sens,
        observer,
        last: (0.0, q_plus),
    };
    let ending = d.dopri.integrate(&mut flow, 0.0, &mut d.z[..dim], tol)?;
    d.stats = d.dopri.stats();
    let t_c = match ending {
        Ending::Touchdown { t } => t,
        Ending::Fell(f) => return Err(ModelError::Fell(f)),
    };
    d.t_c = t_c;
    let mut q_end = q_plus;
    q_end.phi[..k].copy_from_slice(&d.z[..k]);
    q_end.dphi[..k].copy_from_slice(&d.z[k..2 * k]);
    check_state("touchdown state", &q_end)?;
    d.q_end = q_end;
    w.project(&q_end, u, &mut d.x_next);
    if !sens {
        return Ok(());
    }
    // sensitivities at touchdown, full layout
    for p in 0..np {
        let off = 2 * k * (1 + p);
        for i in 0..k {
            d.qsens[i * np + p] = d.z[off + i];
            d.qsens[(n + i) * np + p] = d.z[off + k + i];
        }
    }
    // f at touchdown
    let mut f = [0.0; 2 * MAX_LINKS + 2];
    let dz = d.dopri.last_derivative();
    f[..k].copy_from_slice(&dz[..k]);
    f[n..n + k].copy_from_slice(&dz[k..2 * k]);
    // ∂φ/∂[q; u]
    let mut qu = [0.0; crate::ad::MAX_AD];
    q_end.to_flat(&mut qu[..nq]);
    qu[nq..nq + nu].copy_from_slice(u);
    let mut val = [0.0; crate::ad::MAX_AD];
    jacobian(
        &qu[..nq + nu],
        1,
        |v, o| {
            let q = FullState::from_flat(n, &v[..nq]);
            o[0] = w.guard(&q, &v[nq..]);
        },
        &mut val,
        &mut d.jg,
    );
    let denom: f64 = (0..nq).map(|i| d.jg[i] * f[i]).sum();
    if denom.abs() < 1e-12 {
        return Err(ModelError::Infeasible(
            "grazing touchdown: the foot meets the ground tangentially".into(),
        ));
    }
    // (B.12), (B.13), then dq/dp = ∂q/∂p + f ∂t_c/∂p
    for p in 0..np {
        let mut num: f64 = (0..nq).map(|i| d.jg[i] * d.qsens[i * np + p]).sum();
        if p >= nx {
            num += d.jg[nq + p - nx];
        }
        d.dtc[p] = -num / denom;
        for i in 0..nq {
            d.qsens[i * np + p] += f[i] * d.dtc[p];
        }
    }
    // ∂D/∂[q; u]
    jacobian(
        &qu[..nq + nu],
        nx,
        |v, o| {
            let q = FullState::from_flat(n, &v[..nq]);
            w.project(&q, &v[nq..], o);
        },
        &mut val,
        &mut d.jv,
    );
    let m = nq + nu;
    for i in 0..nx {
        for p in 0..np {
            let mut acc: f64 = (0..nq).map(|r| d.jv[i * m + r] * d.qsens[r * np + p]).sum();
            if p >= nx {
                acc += d.jv[i * m + nq + p - nx];
                d.b[(i, p - nx)] = acc;
            } else {
                d.a[(i, p)] = acc;
            }
        }
    }
    Ok(())
}

/// qsens ← ∂q⁺/∂[x, u] = [∂M/∂q ∂D⁻¹/∂x, ∂M/∂u].
fn initial_sensitivities<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
) -> Result<(), ModelError> {
    let (nx, nu, n) = (d.nx, d.nu, d.n);
    let nq = 2 * n + 2;
    let np = nx + nu;
    let mut val = [0.0; crate::ad::MAX_AD];
    jacobian(
        x,
        nq,
        |v, o| {
            let mut q = FullState::<Dual64>::zeros(n);
            // feasibility was checked on the f64 path
            let _ = w.unproject(v, &mut q);
            q.to_flat(o);
        },
        &mut val,
        &mut d.jd,
    );
    let mut qu = [0.0; crate::ad::MAX_AD];
    d.q_minus.to_flat(&mut qu[..nq]);
    qu[nq..nq + nu].copy_from_slice(u);
    jacobian(
        &qu[..nq + nu],
        nq,
        |v, o| {
            let q = FullState::from_flat(n, &v[..nq]);
            let mut out = FullState::<Dual64>::zeros(n);
            w.impact(&q, &v[nq..], &mut out);
            out.to_flat(o);
        },
        &mut val,
        &mut d.jm,
    );
    let m = nq + nu;
    for i in 0..nq {
        for p in 0..np {
            d.qsens[i * np + p] = if p < nx {
                (0..nq).map(|r| d.jm[i * m + r] * d.jd[r * nx + p]).sum()
            } else {
                d.jm[i * m + nq + p - nx]
            };
        }
    }
    Ok(())
}

fn check_state(what: &'static str, q: &FullState<f64>) -> Result<(), ModelError> {
    for v in q.phi[..q.n].iter().chain(&q.dphi[..q.n]).chain(&q.base) {
        if !v.is_finite() {
            return Err(ModelError::NonFinite {
                what,
                name: "q".into(),
                value: *v,
            });
        }
    }
    Ok(())
}

/// The largest relative difference between two matrices, |a - b| / max(1, |b|) entry-wise.
pub fn max_rel_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs() / y.abs().max(1.0))
        .fold(0.0, f64::max)
}

impl<T: Num> FullState<T> {
    /// The link angles of the dynamic part (helper for tests).
    pub fn angles(&self) -> &[T] {
        &self.phi[..self.n]
    }
}
