//! The shooting problem: N once-per-step models x[n+1] = P(x[n], u[n]) and the cost the SLQ
//! solver minimizes over them (thesis 4.2.1, (4.20)-(4.24), App. A.0.3).
//!
//! The solver only sees the [`StepModel`] trait; the Poincaré map of any walker is one
//! ([`PoincareModel`]), a linear map is another ([`LinearModel`], for tests against LQR).

use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::{FullState, Walker};
use nalgebra::{DMatrix, DVector};

use crate::terrain_cost::IterateFit;
use crate::PlanError;

/// One evaluation of a step model.
#[derive(Debug, Clone, PartialEq)]
pub struct StepEval {
    pub x_next: DVector<f64>,
    /// A = ∂P/∂x, B = ∂P/∂u (valid when asked for).
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// Step duration, s (NaN for models without time).
    pub t_c: f64,
    /// Mechanical energy at the end of the step, J (NaN for models without one).
    pub energy: f64,
}

impl StepEval {
    pub fn new(nx: usize, nu: usize) -> Self {
        StepEval {
            x_next: DVector::zeros(nx),
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            t_c: f64::NAN,
            energy: f64::NAN,
        }
    }
}

/// A once-per-step map with Jacobians.
pub trait StepModel {
    fn nx(&self) -> usize;
    fn nu(&self) -> usize;
    /// x_next = P(x, u), and A, B when `jacobians`.
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError>;
    /// Energy of a section state, J (NaN when the model has none).
    fn energy(&self, _x: &DVector<f64>) -> f64 {
        f64::NAN
    }
    /// An independent copy of this map for another thread, which must step bit-identically to
    /// this one: the SLQ solver linearizes the steps of a rollout on several threads with
    /// these ([`SlqOptions::threads`](crate::SlqOptions::threads)). `None` (the default)
    /// keeps the linearization on the caller's thread.
    fn fork(&self) -> Option<Box<dyn StepModel + Send>> {
        None
    }
}

/// The Poincaré map of a walker (4.7).
#[derive(Debug, Clone)]
pub struct PoincareModel<W: Walker> {
    pub walker: W,
    pub settings: Settings,
    /// Analytic (App. B) or finite differences.
    pub method: JacobianMethod,
    data: StepData,
}

impl<W: Walker> PoincareModel<W> {
    pub fn new(walker: W, settings: Settings, method: JacobianMethod) -> Self {
        let data = StepData::new(&walker);
        PoincareModel {
            walker,
            settings,
            method,
            data,
        }
    }
}

impl<W: Walker + Clone + Send + 'static> StepModel for PoincareModel<W> {
    fn nx(&self) -> usize {
        self.walker.nx()
    }
    fn nu(&self) -> usize {
        self.walker.nu()
    }
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        let jac = jacobians.then_some(self.method);
        step(
            &self.walker,
            &mut self.data,
            x.as_slice(),
            u.as_slice(),
            jac,
            &self.settings,
        )?;
        out.x_next.copy_from_slice(&self.data.x_next);
        if jacobians {
            out.a.copy_from(&self.data.a);
            out.b.copy_from(&self.data.b);
        }
        out.t_c = self.data.t_c;
        out.energy = self.walker.energy(&self.data.q_end);
        Ok(())
    }
    fn energy(&self, x: &DVector<f64>) -> f64 {
        let mut q = FullState::<f64>::zeros(self.walker.chain().dof());
        match self.walker.unproject(x.as_slice(), &mut q) {
            Ok(()) => self.walker.energy(&q),
            Err(_) => f64::NAN,
        }
    }
    /// A clone: the walker and settings are data, the scratch buffers are overwritten by every
    /// step (nothing carries over from one step to the next), so the copy steps bit for bit
    /// like the original.
    fn fork(&self) -> Option<Box<dyn StepModel + Send>> {
        Some(Box::new(self.clone()))
    }
}

/// x[n+1] = A x[n] + B u[n] + c.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DVector<f64>,
}

impl StepModel for LinearModel {
    fn nx(&self) -> usize {
        self.a.nrows()
    }
    fn nu(&self) -> usize {
        self.b.ncols()
    }
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        out.x_next = &self.a * x + &self.b * u + &self.c;
        if jacobians {
            out.a.copy_from(&self.a);
            out.b.copy_from(&self.b);
        }
        Ok(())
    }
    fn fork(&self) -> Option<Box<dyn StepModel + Send>> {
        Some(Box::new(self.clone()))
    }
}

/// A quadratic terrain cost on the foothold coordinate f (4.23), (4.24):
/// p(f) = c0 + c1 (f - center) + c2 (f - center)², of any curvature.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FootholdCost {
    pub center: f64,
    pub c: [f64; 3],
}

impl FootholdCost {
    pub fn value(&self, f: f64) -> f64 {
        let d = f - self.center;
        self.c[0] + self.c[1] * d + self.c[2] * d * d
    }
    pub fn gradient(&self, f: f64) -> f64 {
        self.c[1] + 2.0 * self.c[2] * (f - self.center)
    }
    pub fn hessian(&self) -> f64 {
        2.0 * self.c[2]
    }
}

/// Weights of the cost (App. A.0.3), diagonal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Weights {
    /// State tracking Q (n_x).
    pub q: DVector<f64>,
    /// Control tracking R (n_u).
    pub r: DVector<f64>,
    /// Terminal Q_N (n_x); heavy, so that the last step regains the nominal gait (4.2.1).
    pub q_final: DVector<f64>,
    /// Weight of the terrain polynomials.
    pub terrain: f64,
}

/// The cost of an N-step plan:
/// Σ_n ½|x_n - x_d,n|²_Q + ½|u_n - u_d,n|²_R + w p_n(f(x_n))  +  ½|x_N - x_d,N|²_QN + w p_N(f(x_N)),
/// with the foothold f(x) = sᵀ x (for the walkers: x_stance + step). The terrain term of x_0 is
/// a constant (x_0 is given) and left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Cost {
    pub weights: Weights,
    /// Desired states x_d,0..N.
    pub x_des: Vec<DVector<f64>>,
    /// Desired controls u_d,0..N-1.
    pub u_des: Vec<DVector<f64>>,
    /// Foothold selector s (f = sᵀ x); zero for no terrain cost.
    pub foothold: DVector<f64>,
    /// Fixed terrain polynomial of each pre-impact state x_1..x_N (index n-1), if any; used
    /// only when `terrain_fit` is `None`.
    pub terrain: Vec<Option<FootholdCost>>,
    /// The terrain-cost cloud fitted around each state's own foothold (thesis 4.2): the terrain
    /// term of x_n is then p(f(x_n)) for the polynomial p fitted around f(x_n), and its
    /// derivatives are that polynomial's, so SLQ's quadratic model is refitted around the
    /// current iterate at every backward pass. Overrides `terrain`.
    pub terrain_fit: Option<IterateFit>,
}

/// Derivatives of one stage's cost.
#[derive(Debug, Clone)]
pub struct StageDerivatives {
    pub lx: DVector<f64>,
    pub lu: DVector<f64>,
    pub lxx: DMatrix<f64>,
    pub luu: DMatrix<f64>,
    pub lux: DMatrix<f64>,
}

impl StageDerivatives {
    /// Zero derivatives of a stage with `nx` states and `nu` controls.
    pub fn zeros(nx: usize, nu: usize) -> Self {
        StageDerivatives {
            lx: DVector::zeros(nx),
            lu: DVector::zeros(nu),
            lxx: DMatrix::zeros(nx, nx),
            luu: DMatrix::zeros(nu, nu),
            lux: DMatrix::zeros(nu, nx),
        }
    }
}

/// The temporaries of a cost evaluation ([`Cost::total_in`]), made once per solve so that the
/// SLQ iterations allocate nothing.
#[derive(Debug, Clone)]
pub struct CostScratch {
    dx: DVector<f64>,
    dx2: DVector<f64>,
    du: DVector<f64>,
    du2: DVector<f64>,
}

impl CostScratch {
    pub fn new(nx: usize, nu: usize) -> Self {
        CostScratch {
            dx: DVector::zeros(nx),
            dx2: DVector::zeros(nx),
            du: DVector::zeros(nu),
            du2: DVector::zeros(nu),
        }
    }
}

/// (v - v_des)∘(v - v_des) into `sq` (the difference into `d`), as the tracking terms weight it.
fn squared<'a>(
    v: &DVector<f64>,
    v_des: &DVector<f64>,
    d: &mut DVector<f64>,
    sq: &'a mut DVector<f64>,
) -> &'a DVector<f64> {
    v.sub_to(v_des, d);
    sq.copy_from(d);
    sq.component_mul_assign(d);
    sq
}

/// `m` := diag(`v`).
fn set_diagonal(m: &mut DMatrix<f64>, v: &DVector<f64>) {
    m.fill(0.0);
    m.set_diagonal(v);
}

impl Cost {
    pub fn horizon(&self) -> usize {
        self.u_des.len()
    }

    /// The terrain polynomial of state n at x: the fit around x's foothold with `terrain_fit`,
    /// else the fixed one of step n. None for x_0 (given, a constant) and where there is none.
    pub fn terrain_at(&self, n: usize, x: &DVector<f64>) -> Option<FootholdCost> {
        if n == 0 || n > self.horizon() {
            return None;
        }
        match &self.terrain_fit {
            // the fit around x's own foothold, as a polynomial whose value and slope at that
            // foothold are the fitted cost and its exact derivative along the foothold
            Some(fit) => fit.at(self.foothold.dot(x)).map(|m| FootholdCost {
                center: m.poly.center,
                c: [m.poly.c[0], m.value_gradient, m.poly.c[2]],
            }),
            None => self.terrain.get(n - 1).copied().flatten(),
        }
    }

    /// The terrain term of state n alone (for reporting the footstep cost).
    pub fn terrain_value(&self, n: usize, x: &DVector<f64>) -> f64 {
        self.terrain_at(n, x).map_or(0.0, |p| {
            self.weights.terrain * p.value(self.foothold.dot(x))
        })
    }

    /// Stage cost L_n(x, u).
    pub fn stage(&self, n: usize, x: &DVector<f64>, u: &DVector<f64>) -> f64 {
        self.stage_in(n, x, u, &mut CostScratch::new(x.len(), u.len()))
    }

    /// [`Cost::stage`] with its temporaries in `s`: allocates nothing (the SLQ iterations' own).
    pub fn stage_in(
        &self,
        n: usize,
        x: &DVector<f64>,
        u: &DVector<f64>,
        s: &mut CostScratch,
    ) -> f64 {
        let dx = squared(x, &self.x_des[n], &mut s.dx, &mut s.dx2);
        let du = squared(u, &self.u_des[n], &mut s.du, &mut s.du2);
        0.5 * dx.dot(&self.weights.q) + 0.5 * du.dot(&self.weights.r) + self.terrain_value(n, x)
    }

    /// Terminal cost Φ(x_N).
    pub fn terminal(&self, x: &DVector<f64>) -> f64 {
        let nu = self.weights.r.len();
        self.terminal_in(x, &mut CostScratch::new(x.len(), nu))
    }

    /// [`Cost::terminal`] with its temporaries in `s`.
    pub fn terminal_in(&self, x: &DVector<f64>, s: &mut CostScratch) -> f64 {
        let n = self.horizon();
        let dx = squared(x, &self.x_des[n], &mut s.dx, &mut s.dx2);
        0.5 * dx.dot(&self.weights.q_final) + self.terrain_value(n, x)
    }

    /// Total cost of a trajectory.
    pub fn total(&self, xs: &[DVector<f64>], us: &[DVector<f64>]) -> f64 {
        let nu = self.weights.r.len();
        self.total_in(xs, us, &mut CostScratch::new(self.weights.q.len(), nu))
    }

    /// [`Cost::total`] with its temporaries in `s`.
    pub fn total_in(&self, xs: &[DVector<f64>], us: &[DVector<f64>], s: &mut CostScratch) -> f64 {
        let n = self.horizon();
        (0..n)
            .map(|i| self.stage_in(i, &xs[i], &us[i], s))
            .sum::<f64>()
            + self.terminal_in(&xs[n], s)
    }

    /// Adds the terrain term's gradient and Hessian at state n to `lx`, `lxx`:
    /// w p'(f) s and w p''(f) s sᵀ.
    fn add_terrain(
        &self,
        n: usize,
        x: &DVector<f64>,
        lx: &mut DVector<f64>,
        lxx: &mut DMatrix<f64>,
    ) {
        if let Some(p) = self.terrain_at(n, x) {
            let w = self.weights.terrain;
            let s = &self.foothold;
            let f = s.dot(x);
            let g = w * p.gradient(f);
            for i in 0..s.len() {
                lx[i] += s[i] * g;
            }
            let h = w * p.hessian();
            for j in 0..s.len() {
                for i in 0..s.len() {
                    lxx[(i, j)] += s[i] * s[j] * h;
                }
            }
        }
    }

    pub fn stage_derivatives(
        &self,
        n: usize,
        x: &DVector<f64>,
        u: &DVector<f64>,
    ) -> StageDerivatives {
        let mut d = StageDerivatives::zeros(x.len(), u.len());
        self.stage_derivatives_into(n, x, u, &mut d);
        d
    }

    /// [`Cost::stage_derivatives`] into `d` (sized for the model): allocates nothing.
    pub fn stage_derivatives_into(
        &self,
        n: usize,
        x: &DVector<f64>,
        u: &DVector<f64>,
        d: &mut StageDerivatives,
    ) {
        x.sub_to(&self.x_des[n], &mut d.lx);
        d.lx.component_mul_assign(&self.weights.q);
        u.sub_to(&self.u_des[n], &mut d.lu);
        d.lu.component_mul_assign(&self.weights.r);
        set_diagonal(&mut d.lxx, &self.weights.q);
        self.add_terrain(n, x, &mut d.lx, &mut d.lxx);
        set_diagonal(&mut d.luu, &self.weights.r);
        d.lux.fill(0.0);
    }

    pub fn terminal_derivatives(&self, x: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
        let mut lx = DVector::zeros(x.len());
        let mut lxx = DMatrix::zeros(x.len(), x.len());
        self.terminal_derivatives_into(x, &mut lx, &mut lxx);
        (lx, lxx)
    }

    /// [`Cost::terminal_derivatives`] into `lx`, `lxx`: allocates nothing.
    pub fn terminal_derivatives_into(
        &self,
        x: &DVector<f64>,
        lx: &mut DVector<f64>,
        lxx: &mut DMatrix<f64>,
    ) {
        let n = self.horizon();
        x.sub_to(&self.x_des[n], lx);
        lx.component_mul_assign(&self.weights.q_final);
        set_diagonal(lxx, &self.weights.q_final);
        self.add_terrain(n, x, lx, lxx);
    }

    /// Shift the horizon by one step for MPC: drop stage 0, repeat the last desired state and
    /// control at the end, and take the terrain polynomial of the new last step from `next`.
    pub fn shift(&mut self, next: Option<FootholdCost>) {
        if self.u_des.is_empty() {
            return;
        }
        self.x_des.remove(0);
        let last_x = self.x_des[self.x_des.len() - 1].clone();
        self.x_des.push(last_x);
        self.u_des.remove(0);
        let last_u = self.u_des[self.u_des.len() - 1].clone();
        self.u_des.push(last_u);
        if !self.terrain.is_empty() {
            self.terrain.remove(0);
            self.terrain.push(next);
        }
    }
}
