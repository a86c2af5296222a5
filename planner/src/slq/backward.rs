//! Step 4 of SLQ (thesis 4.2.1): the backward Riccati recursion (4.25)-(4.31) about a rollout,
//! with the control bounds of App. A.1 (the stage's quadratic model minimized over the box, the
//! gains of the controls at a bound zeroed) and the section constraints' first-order
//! corrections.

use nalgebra::{DMatrix, DVector};

use super::{Bounds, Gains, Rollout, SectionConstraint, SlqOptions};
use crate::problem::Cost;
use crate::{qp, PlanError};

/// The backward Riccati recursion (4.25)-(4.31) about a rollout, regularized by μ. `None` when
/// H is not positive definite at some stage.
pub(super) fn backward_pass(
    cost: &Cost,
    r: &Rollout,
    mu: f64,
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
) -> Result<Option<Gains>, PlanError> {
    let n = r.u.len();
    let (mut s_vec, mut s_mat) = cost.terminal_derivatives(&r.x[n]);
    let mut uff = vec![DVector::zeros(0); n];
    let mut k = vec![DMatrix::zeros(0, 0); n];
    let mut uff_norm: f64 = 0.0;
    let mut expected = 0.0;
    for i in (0..n).rev() {
        let d = cost.stage_derivatives(i, &r.x[i], &r.u[i]);
        let (a, b) = (&r.a[i], &r.b[i]);
        let sa = &s_mat * a;
        let sb = &s_mat * b;
        // (4.25)-(4.27): g, G, H
        let qx = &d.lx + a.transpose() * &s_vec;
        let qu = &d.lu + b.transpose() * &s_vec;
        let qxx = &d.lxx + a.transpose() * &sa;
        let quu = &d.luu + b.transpose() * &sb;
        let qux = &d.lux + b.transpose() * &sa;
        let mut h = quu.clone();
        for j in 0..h.nrows() {
            h[(j, j)] += mu;
        }
        let h = 0.5 * (&h + h.transpose());
        let Some(chol) = h.clone().cholesky() else {
            return Ok(None);
        };
        // (4.28), (4.29)
        let mut kff = -chol.solve(&qu);
        let mut kfb = -chol.solve(&qux);
        if let Some(bounds) = &opts.bounds {
            constrain_stage(&h, &qu, &qux, &r.u[i], bounds, &mut kff, &mut kfb)?;
        }
        // first-order section constraints on x_{i+1}: ∂g/∂x B δu ≤ -g
        let rows: Vec<(DVector<f64>, f64)> = constraints
            .iter()
            .filter_map(|c| c.eval(i + 1, &r.x[i + 1]))
            .map(|(g, dg)| (b.transpose() * dg, -g))
            .collect();
        if !rows.is_empty() {
            constrain_section(
                &h,
                &qu,
                &qux,
                &r.u[i],
                opts.bounds.as_ref(),
                &rows,
                &mut kff,
                &mut kfb,
            )?;
        }
        // (4.30), (4.31)
        let kt = kfb.transpose();
        s_mat = &qxx + &kt * &quu * &kfb + &kt * &qux + qux.transpose() * &kfb;
        s_mat = 0.5 * (&s_mat + s_mat.transpose());
        s_vec = &qx + &kt * &quu * &kff + &kt * &qu + qux.transpose() * &kff;
        uff_norm = uff_norm.max(kff.norm());
        expected += kff.dot(&qu) + 0.5 * kff.dot(&(&quu * &kff));
        uff[i] = kff;
        k[i] = kfb;
    }
    Ok(Some(Gains {
        uff,
        k,
        uff_norm,
        expected,
    }))
}

/// App. A.1: where u + u_ff leaves the box, minimize the stage model ½ δᵀ H δ + gᵀ δ over
/// lower - u ≤ δ ≤ upper - u (clarabel); zero the gains of the controls that end at a bound and
/// solve the free ones' gains on the reduced H.
fn constrain_stage(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    gx: &DMatrix<f64>,
    u: &DVector<f64>,
    bounds: &Bounds,
    kff: &mut DVector<f64>,
    kfb: &mut DMatrix<f64>,
) -> Result<(), PlanError> {
    let m = u.len();
    let lo = &bounds.lower - u;
    let hi = &bounds.upper - u;
    let tol = 1e-12;
    let inside = (0..m).all(|j| kff[j] >= lo[j] - tol && kff[j] <= hi[j] + tol);
    if inside {
        return Ok(());
    }
    let delta = box_qp(h, g, &lo, &hi)?;
    let active: Vec<bool> = (0..m)
        .map(|j| {
            delta[j] <= lo[j] + 1e-7 * (1.0 + lo[j].abs())
                || delta[j] >= hi[j] - 1e-7 * (1.0 + hi[j].abs())
        })
        .collect();
    // the QP's answer, snapped into the box
    for j in 0..m {
        kff[j] = delta[j].clamp(lo[j], hi[j]);
    }
    let free: Vec<usize> = (0..m).filter(|&j| !active[j]).collect();
    kfb.fill(0.0);
    if !free.is_empty() {
        let hff = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
        let gxf = DMatrix::from_fn(free.len(), gx.ncols(), |a, c| gx[(free[a], c)]);
        if let Some(ch) = hff.cholesky() {
            let kf = -ch.solve(&gxf);
            for (a, &j) in free.iter().enumerate() {
                kfb.row_mut(j).copy_from(&kf.row(a));
            }
        }
    }
    Ok(())
}

/// The stage QP with section-constraint rows cᵀ δ ≤ d (and the box, if any). Nothing changes
/// when the current step already satisfies them. Otherwise the feedforward is the QP's solution
/// and the feedback gains satisfy M K = 0 for the active rows M (the KKT system of the stage with
/// those rows as equalities), so that feedback does not push the state across them.
#[allow(clippy::too_many_arguments)]
fn constrain_section(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    gx: &DMatrix<f64>,
    u: &DVector<f64>,
    bounds: Option<&Bounds>,
    rows: &[(DVector<f64>, f64)],
    kff: &mut DVector<f64>,
    kfb: &mut DMatrix<f64>,
) -> Result<(), PlanError> {
    let tol = 1e-10;
    if rows.iter().all(|(c, d)| c.dot(kff) <= d + tol) {
        return Ok(());
    }
    let m = u.len();
    let mut all: Vec<(DVector<f64>, f64)> = rows.to_vec();
    if let Some(b) = bounds {
        for j in 0..m {
            let mut e = DVector::zeros(m);
            e[j] = 1.0;
            all.push((e.clone(), b.upper[j] - u[j]));
            all.push((-e, u[j] - b.lower[j]));
        }
    }
    let gm = DMatrix::from_fn(all.len(), m, |r, c| all[r].0[c]);
    let hv = DVector::from_fn(all.len(), |r, _| all[r].1);
    let delta = qp::solve(h, g, &gm, &hv)?;
    kff.copy_from(&delta);
    let active: Vec<usize> = (0..all.len())
        .filter(|&r| all[r].0.dot(&delta) >= all[r].1 - 1e-7 * (1.0 + all[r].1.abs()))
        .collect();
    let Some(hinv) = h.clone().try_inverse() else {
        return Ok(());
    };
    let k0 = -(&hinv * gx);
    if active.is_empty() {
        kfb.copy_from(&k0);
        return Ok(());
    }
    let mm = DMatrix::from_fn(active.len(), m, |r, c| all[active[r]].0[c]);
    let s = &mm * &hinv * mm.transpose();
    match s.pseudo_inverse(1e-12) {
        Ok(sinv) => {
            let k = &k0 - &hinv * mm.transpose() * sinv * (&mm * &k0);
            kfb.copy_from(&k);
        }
        Err(_) => kfb.fill(0.0),
    }
    Ok(())
}

/// min ½ δᵀ H δ + gᵀ δ over lo ≤ δ ≤ hi with clarabel, on the problem scaled to a unit
/// diagonal (the controls mix impulses in N s with gains in N m/rad). Should clarabel stop short,
/// a primal active-set method finishes the (small, strictly convex) problem exactly.
fn box_qp(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> Result<DVector<f64>, PlanError> {
    let m = g.len();
    let d = DVector::from_fn(m, |i, _| 1.0 / h[(i, i)].max(1e-300).sqrt());
    let hs = DMatrix::from_fn(m, m, |i, j| d[i] * h[(i, j)] * d[j]);
    let gs = g.component_mul(&d);
    let mut gm = DMatrix::zeros(2 * m, m);
    let mut hv = DVector::zeros(2 * m);
    for j in 0..m {
        gm[(j, j)] = 1.0;
        hv[j] = hi[j] / d[j];
        gm[(m + j, j)] = -1.0;
        hv[m + j] = -lo[j] / d[j];
    }
    match qp::solve(&hs, &gs, &gm, &hv) {
        Ok(z) => Ok(z.component_mul(&d)),
        Err(qp::QpError::Failed(_)) => Ok(active_set_box_qp(h, g, lo, hi)),
        Err(e) => Err(e.into()),
    }
}

/// Exact primal active-set solution of a strictly convex box QP.
fn active_set_box_qp(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> DVector<f64> {
    let m = g.len();
    // -1 at lower, +1 at upper, 0 free
    let mut at = vec![0i8; m];
    let mut x = DVector::zeros(m);
    for _ in 0..4 * m + 8 {
        for j in 0..m {
            x[j] = match at[j] {
                -1 => lo[j],
                1 => hi[j],
                _ => x[j],
            };
        }
        let free: Vec<usize> = (0..m).filter(|&j| at[j] == 0).collect();
        if !free.is_empty() {
            let hff = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
            let mut rhs = DVector::from_fn(free.len(), |a, _| -g[free[a]]);
            for (a, &i) in free.iter().enumerate() {
                for j in 0..m {
                    if at[j] != 0 {
                        rhs[a] -= h[(i, j)] * x[j];
                    }
                }
            }
            if let Some(ch) = hff.cholesky() {
                let xf = ch.solve(&rhs);
                for (a, &i) in free.iter().enumerate() {
                    x[i] = xf[a];
                }
            }
        }
        let mut changed = false;
        for j in 0..m {
            if at[j] == 0 && (x[j] < lo[j] || x[j] > hi[j]) {
                at[j] = if x[j] < lo[j] { -1 } else { 1 };
                changed = true;
            }
        }
        if !changed {
            // release a bound whose multiplier has the wrong sign
            let grad = h * &x + g;
            if let Some(j) =
                (0..m).find(|&j| (at[j] == -1 && grad[j] < 0.0) || (at[j] == 1 && grad[j] > 0.0))
            {
                at[j] = 0;
            } else {
                break;
            }
        }
    }
    DVector::from_fn(m, |j, _| x[j].clamp(lo[j], hi[j]))
}
