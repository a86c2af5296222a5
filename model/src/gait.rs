//! Period-one gaits: fixed points of the Poincaré map (4.1.3) and their stability.
//!
//! On terrain that is uniform in x (flat, or a constant slope) P commutes with translation, so a
//! period-one gait is a fixed point of P modulo the stance-foot coordinate: P(x) = x + [step, 0,
//! …]. Newton's method solves P_rel(x_rel) = x_rel on the other coordinates with the analytic A;
//! the gait's stability is given by the eigenvalues of A restricted to them (the translation adds
//! one eigenvalue 1 that says nothing about stability).
//!
//! For walkers that cannot walk passively (the CGW on flat ground, the 5-link), some controls are
//! solved for as well, with as many section coordinates pinned to given values.

use nalgebra::{Complex, DMatrix, DVector};

use crate::actuator::FiveLinkSpec;
use crate::integrate::Tolerances;
use crate::models::reference::Reference;
use crate::models::{AnyWalker, CompassGait, FiveLink, InvertedPendulum, ModelKind, Walker};
use crate::poincare::{step, JacobianMethod, Settings, StepData};
use crate::terrain::Terrain;
use crate::ModelError;

/// What to solve for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GaitSpec {
    /// Indices of controls that Newton may change.
    pub free_controls: Vec<usize>,
    /// Section coordinates held at a value instead (as many as `free_controls`).
    pub pinned: Vec<(usize, f64)>,
    /// Residual tolerance (max-norm).
    pub tol: f64,
    pub max_iterations: usize,
}

impl GaitSpec {
    pub fn passive() -> Self {
        GaitSpec {
            free_controls: vec![],
            pinned: vec![],
            tol: 1e-10,
            max_iterations: 40,
        }
    }
}

/// A period-one gait.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    /// Pre-impact section state, with the stance foot at x = 0.
    pub x: Vec<f64>,
    /// Controls that produce it.
    pub u: Vec<f64>,
    /// A at the fixed point (full section).
    pub a: DMatrix<f64>,
    /// B at the fixed point.
    pub b: DMatrix<f64>,
    /// Eigenvalues of A without the translation coordinate.
    pub eigenvalues: Vec<Complex<f64>>,
    pub period_s: f64,
    pub step_length_m: f64,
    pub speed_mps: f64,
    /// Final residual (max-norm) and Newton iterations used.
    pub residual: f64,
    pub iterations: usize,
}

impl Gait {
    /// All eigenvalues strictly inside the unit circle.
    pub fn is_stable(&self) -> bool {
        self.eigenvalues.iter().all(|e| e.norm() < 1.0)
    }

    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max)
    }
}

/// Iterate P from `x` under fixed `u` for `steps` steps (the walker's own basin pulls a stable
/// gait in); returns the last section state moved back to x_stance = 0.
pub fn settle<W: Walker>(
    w: &W,
    x: &[f64],
    u: &[f64],
    steps: usize,
    settings: &Settings,
) -> Result<Vec<f64>, ModelError> {
    let mut data = StepData::new(w);
    let mut x = x.to_vec();
    for _ in 0..steps {
        step(w, &mut data, &x, u, None, settings)?;
        x.copy_from_slice(&data.x_next);
        x[0] = 0.0;
    }
    Ok(x)
}

/// Newton's method on the periodicity residual, from the guess (x0, u0).
pub fn find_gait<W: Walker>(
    w: &W,
    x0: &[f64],
    u0: &[f64],
    spec: &GaitSpec,
    settings: &Settings,
) -> Result<Gait, ModelError> {
    let nx = w.nx();
    if spec.pinned.len() != spec.free_controls.len() {
        return Err(ModelError::NoGait(
            "pin as many section coordinates as free controls".into(),
        ));
    }
    let mut x = x0.to_vec();
    let mut u = u0.to_vec();
    x[0] = 0.0;
    for &(i, v) in &spec.pinned {
        x[i] = v;
    }
    // unknowns: free section coordinates (1.., not pinned), then free controls
    let free_x: Vec<usize> = (1..nx)
        .filter(|i| !spec.pinned.iter().any(|p| p.0 == *i))
        .collect();
    let nk = free_x.len() + spec.free_controls.len();
    let mut data = StepData::new(w);
    let residual = |data: &StepData, x: &[f64]| -> DVector<f64> {
        DVector::from_iterator(nx - 1, (1..nx).map(|i| data.x_next[i] - x[i]))
    };
    let mut iterations = 0;
    let mut r_norm = f64::INFINITY;
    for it in 0..spec.max_iterations {
        iterations = it;
        step(
            w,
            &mut data,
            &x,
            &u,
            Some(JacobianMethod::Analytic),
            settings,
        )?;
        let r = residual(&data, &x);
        r_norm = r.amax();
        if r_norm < spec.tol {
            break;
        }
        let mut jm = DMatrix::zeros(nx - 1, nk);
        for (col, &j) in free_x.iter().enumerate() {
            for i in 1..nx {
                jm[(i - 1, col)] = data.a[(i, j)] - if i == j { 1.0 } else { 0.0 };
            }
        }
        for (c, &j) in spec.free_controls.iter().enumerate() {
            for i in 1..nx {
                jm[(i - 1, free_x.len() + c)] = data.b[(i, j)];
            }
        }
        let dk = jm
            .clone()
            .svd(true, true)
            .solve(&(-&r), 1e-12)
            .map_err(|e| ModelError::NoGait(format!("Newton step: {e}")))?;
        // damped update: halve until the residual decreases or the step stays feasible
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..20 {
            let (mut xt, mut ut) = (x.clone(), u.clone());
            for (col, &j) in free_x.iter().enumerate() {
                xt[j] += alpha * dk[col];
            }
            for (c, &j) in spec.free_controls.iter().enumerate() {
                ut[j] += alpha * dk[free_x.len() + c];
            }
            if let Ok(()) = step(w, &mut data, &xt, &ut, None, settings).map(|_| ()) {
                let rt = residual(&data, &xt).amax();
                if rt < r_norm {
                    x = xt;
                    u = ut;
                    accepted = true;
                    break;
                }
            }
            alpha *= 0.5;
        }
        if !accepted {
            return Err(ModelError::NoGait(format!(
                "Newton stalled at residual {r_norm:.3e}"
            )));
        }
    }
    if r_norm >= spec.tol {
        step(
            w,
            &mut data,
            &x,
            &u,
            Some(JacobianMethod::Analytic),
            settings,
        )?;
        r_norm = residual(&data, &x).amax();
        if r_norm >= spec.tol {
            return Err(ModelError::NoGait(format!(
                "no convergence in {} iterations (residual {r_norm:.3e})",
                spec.max_iterations
            )));
        }
    }
    let a_rel = data.a.view((1, 1), (nx - 1, nx - 1)).clone_owned();
    let eigenvalues = a_rel.complex_eigenvalues().iter().copied().collect();
    let period_s = data.t_c;
    let step_length_m = x[1];
    Ok(Gait {
        x,
        u,
        a: data.a.clone(),
        b: data.b.clone(),
        eigenvalues,
        period_s,
        step_length_m,
        speed_mps: step_length_m / period_s,
        residual: r_norm,
        iterations,
    })
}

/// The gait every later stage plans from: the passive gait on a slope (CGW, NIP), a gait driven
/// by the rear-toe impulse on flat ground (CGW), or the controlled gait of the 5-link. For the
/// CGW the returned walker carries this gait as the reference its hip PD acts about.
pub fn starting_gait(
    kind: ModelKind,
    slope: f64,
    settings: &Settings,
) -> Result<(AnyWalker, Gait), ModelError> {
    starting_gait_of(kind, slope, settings, &FiveLinkSpec::default())
}

/// [`starting_gait`] with the 5-link built as `spec` says (its actuators, its inertias); the
/// other models ignore `spec`.
pub fn starting_gait_of(
    kind: ModelKind,
    slope: f64,
    settings: &Settings,
    spec: &FiveLinkSpec,
) -> Result<(AnyWalker, Gait), ModelError> {
    let terrain = if slope == 0.0 {
        Terrain::flat()
    } else {
        Terrain::sloped(slope)
    };
    match kind {
        ModelKind::Cgw => {
            let w = CompassGait::thesis(terrain)?;
            let passive = w.passive_control();
            let gait = if slope > 0.0 {
                let x = settle(&w, &[0.0, 0.5, -1.2, 1.0], &passive, 40, settings)?;
                find_gait(&w, &x, &passive, &GaitSpec::passive(), settings)?
            } else {
                // continue from the passive 3° gait: pin its step, free the rear-toe impulse
                let slope_w = w.on(Terrain::sloped(3f64.to_radians()));
                let x = settle(&slope_w, &[0.0, 0.5, -1.2, 1.0], &passive, 40, settings)?;
                let g3 = find_gait(&slope_w, &x, &passive, &GaitSpec::passive(), settings)?;
                let mut u = passive.clone();
                u[1] = 1.0;
                let spec = GaitSpec {
                    free_controls: vec![1],
                    pinned: vec![(1, g3.x[1])],
                    ..GaitSpec::passive()
                };
                find_gait(&w, &g3.x, &u, &spec, settings)?
            };
            let reference = cgw_reference(&w, &gait, settings)?;
            Ok((AnyWalker::Cgw(w.with_reference(reference)), gait))
        }
        ModelKind::Nip => {
            if slope <= 0.0 {
                return Err(ModelError::NoGait(
                    "the NIP is passive: on level or uphill ground every impact loses energy and \
                     foot placement adds none, so it has no period-one gait; give a downhill slope"
                        .into(),
                ));
            }
            let w = InvertedPendulum::thesis(terrain)?;
            let step_len = 0.4 * w.leg;
            let spec = GaitSpec {
                free_controls: vec![0],
                pinned: vec![(1, step_len)],
                ..GaitSpec::passive()
            };
            let u = vec![step_len];
            let x = settle(&w, &[0.0, step_len, -1.2], &u, 30, settings)?;
            let gait = find_gait(&w, &x, &u, &spec, settings)?;
            Ok((AnyWalker::Nip(w), gait))
        }
        ModelKind::FiveLink => {
            let w = FiveLink::of_spec(spec, terrain)?;
            let u = five_link_controls_of(spec);
            let x0 = five_link_guess(&w);
            let x = settle(&w, &x0, &u, 40, settings)?;
            let gait = find_gait(&w, &x, &u, &GaitSpec::passive(), settings)?;
            Ok((AnyWalker::FiveLink(w), gait))
        }
    }
}

/// The 5-link's default once-per-step controls [Kp3, Kp4, Kd3, Kd4, l_step, l_swing].
pub fn five_link_controls() -> Vec<f64> {
    vec![40.0, 30.0, 6.0, 2.0, 0.32, 0.97]
}

/// The 5-link's nominal once-per-step controls for the robot `spec` describes: on the thesis
/// robot's actuators a slower gait whose hips stay below their X5-4s' 3.35 rad/s (Kp4 15, a
/// longer step, the swing leg landing straighter; with [`FiveLinkGains::ON_THE_THESIS_ACTUATORS`]:
/// period 0.90 s, 0.37 m/s, joints within 2 % of their peak torque on 0.9 % of the time; the
/// other candidates in `model/examples/limited_gait_search.rs`), else [`five_link_controls`].
///
/// [`FiveLinkGains::ON_THE_THESIS_ACTUATORS`]: crate::models::five_link::FiveLinkGains::ON_THE_THESIS_ACTUATORS
pub fn five_link_controls_of(spec: &FiveLinkSpec) -> Vec<f64> {
    match spec.actuators.five_link() {
        Some(_) => vec![30.0, 15.0, 3.0, 2.0, 0.36, 0.98],
        None => five_link_controls(),
    }
}

/// A rough pre-impact state of the 5-link to start settling from.
pub fn five_link_guess(w: &FiveLink) -> Vec<f64> {
    let knee = w.knee_for_length(0.97f64);
    vec![0.0, 0.3, 0.0, knee, -0.12, -1.2, 0.0, 1.2, 0.0, 0.0]
}

/// Sample a gait's swing phase as the reference trajectory of the CGW's hip PD.
pub fn cgw_reference(
    w: &CompassGait,
    gait: &Gait,
    settings: &Settings,
) -> Result<Reference, ModelError> {
    let mut t = Vec::new();
    let mut y = Vec::new();
    let tol = Tolerances {
        h_max: 0.01,
        ..settings.tol
    };
    crate::poincare::trajectory(w, &gait.x, &gait.u, &tol, &mut |ti, q, ddphi| {
        if t.last().is_some_and(|&l| ti <= l) {
            return;
        }
        t.push(ti);
        y.extend_from_slice(&[
            q.phi[0],
            q.phi[1] - q.phi[0],
            q.dphi[0],
            q.dphi[1] - q.dphi[0],
        ]);
        y.extend_from_slice(&[ddphi[0], ddphi[1] - ddphi[0]]);
    })?;
    Reference::new(2, t, y)
        .ok_or_else(|| ModelError::NoGait("the gait's swing is too short to sample".into()))
}
