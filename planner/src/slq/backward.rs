//! Step 4 of SLQ (thesis 4.2.1): the backward Riccati recursion (4.25)-(4.31) about a rollout,
//! with the control bounds of App. A.1 (the stage's quadratic model minimized over the box, the
//! gains of the controls at a bound zeroed) and the section constraints' first-order
//! corrections.

use nalgebra::{Cholesky, DMatrix, DVector};

use super::{Bounds, Gains, Rollout, SectionConstraint, SlqOptions};
use crate::problem::{Cost, StageDerivatives};
use crate::{qp, PlanError};

/// The backward pass's temporaries, made once per solve: a pass allocates nothing (but where
/// a section constraint becomes active or a box QP falls back on clarabel). Each product and
/// sum below is the one the expressions of (4.25)-(4.31) evaluate, in their order, into these
/// buffers; with the products column by column ([`mat_mul`]) the gains are bit for bit those
/// of the expressions up to 5 states and controls, and within rounding beyond
/// (`slq/tests.rs`).
pub(super) struct BackwardScratch {
    s_vec: DVector<f64>,
    s_mat: DMatrix<f64>,
    d: StageDerivatives,
    /// Aᵀ, Bᵀ, S A, S B
    at: DMatrix<f64>,
    bt: DMatrix<f64>,
    sa: DMatrix<f64>,
    sb: DMatrix<f64>,
    qx: DVector<f64>,
    qu: DVector<f64>,
    qxx: DMatrix<f64>,
    quu: DMatrix<f64>,
    qux: DMatrix<f64>,
    /// products before they are added: n_x, n_u, n_x × n_x, n_u × n_u, n_u × n_x
    vx: DVector<f64>,
    vu: DVector<f64>,
    mxx: DMatrix<f64>,
    muu: DMatrix<f64>,
    mux: DMatrix<f64>,
    /// H + μ I, and H symmetrized
    h_mu: DMatrix<f64>,
    h: DMatrix<f64>,
    /// Cholesky's matrix, handed back after each factorization
    chol: Option<DMatrix<f64>>,
    kff: DVector<f64>,
    kfb: DMatrix<f64>,
    /// Kᵀ, Kᵀ Q_uu, Q_uxᵀ and the three products of (4.30), the three of (4.31)
    kt: DMatrix<f64>,
    kt_quu: DMatrix<f64>,
    quxt: DMatrix<f64>,
    t2: DMatrix<f64>,
    t3: DMatrix<f64>,
    t4: DMatrix<f64>,
    v2: DVector<f64>,
    v3: DVector<f64>,
    v4: DVector<f64>,
    /// the box relative to u: lower - u, upper - u
    lo: DVector<f64>,
    hi: DVector<f64>,
    boxed: BoxScratch,
}

/// The stage box QP's and the free controls' gains' temporaries, sized n_u (n_u × n_x for the
/// gains' right-hand sides).
pub(super) struct BoxScratch {
    /// Where each control is: -1 at its lower bound, 1 at its upper one, 0 free.
    at: Vec<i8>,
    /// The free controls' indices.
    free: Vec<usize>,
    /// Which controls end at a bound.
    active: Vec<bool>,
    /// The QP's iterate.
    pub(super) delta: DVector<f64>,
    /// A Cholesky factor of the free block of H, column-major.
    factor: Vec<f64>,
    /// Right-hand sides of the free block, column-major, solved in place.
    rhs: Vec<f64>,
}

impl BoxScratch {
    pub(super) fn new(nx: usize, nu: usize) -> Self {
        BoxScratch {
            at: vec![0; nu],
            free: Vec::with_capacity(nu),
            active: vec![false; nu],
            delta: DVector::zeros(nu),
            factor: vec![0.0; nu * nu],
            rhs: vec![0.0; nu * nx.max(1)],
        }
    }
}

impl BackwardScratch {
    pub(super) fn new(nx: usize, nu: usize) -> Self {
        let v = DVector::zeros;
        let m = DMatrix::zeros;
        BackwardScratch {
            s_vec: v(nx),
            s_mat: m(nx, nx),
            d: StageDerivatives::zeros(nx, nu),
            at: m(nx, nx),
            bt: m(nu, nx),
            sa: m(nx, nx),
            sb: m(nx, nu),
            qx: v(nx),
            qu: v(nu),
            qxx: m(nx, nx),
            quu: m(nu, nu),
            qux: m(nu, nx),
            vx: v(nx),
            vu: v(nu),
            mxx: m(nx, nx),
            muu: m(nu, nu),
            mux: m(nu, nx),
            h_mu: m(nu, nu),
            h: m(nu, nu),
            chol: Some(m(nu, nu)),
            kff: v(nu),
            kfb: m(nu, nx),
            kt: m(nx, nu),
            kt_quu: m(nx, nu),
            quxt: m(nx, nu),
            t2: m(nx, nx),
            t3: m(nx, nx),
            t4: m(nx, nx),
            v2: v(nx),
            v3: v(nx),
            v4: v(nx),
            lo: v(nu),
            hi: v(nu),
            boxed: BoxScratch::new(nx, nu),
        }
    }
}

/// out = a b, column by column (nalgebra's own way for matrices of 5 rows or columns or fewer,
/// the CGW's). nalgebra hands larger products (the 5-link's) to matrixmultiply, which allocates
/// its packing buffers on every call: this does not, and at these sizes (n_x ≤ 12) costs no
/// more. The sums are then ordered as for the smaller matrices, so the 5-link's gains differ from
/// matrixmultiply's by rounding (`slq/tests.rs` bounds it).
fn mat_mul(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    for j in 0..b.ncols() {
        out.column_mut(j).gemv(1.0, a, &b.column(j), 0.0);
    }
}

/// out = ½ (m + mᵀ).
fn symmetrize(m: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            out[(i, j)] = 0.5 * (m[(i, j)] + m[(j, i)]);
        }
    }
}

/// The backward Riccati recursion (4.25)-(4.31) about a rollout, regularized by μ, into `g`.
/// `false` when H is not positive definite at some stage (`g` is then partly overwritten).
pub(super) fn backward_pass(
    cost: &Cost,
    r: &Rollout,
    mu: f64,
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
    g: &mut Gains,
    w: &mut BackwardScratch,
) -> Result<bool, PlanError> {
    let n = r.u.len();
    let nu = w.qu.len();
    cost.terminal_derivatives_into(&r.x[n], &mut w.s_vec, &mut w.s_mat);
    let mut uff_norm: f64 = 0.0;
    let mut expected = 0.0;
    for i in (0..n).rev() {
        cost.stage_derivatives_into(i, &r.x[i], &r.u[i], &mut w.d);
        let (a, b) = (&r.a[i], &r.b[i]);
        mat_mul(&w.s_mat, a, &mut w.sa);
        mat_mul(&w.s_mat, b, &mut w.sb);
        a.transpose_to(&mut w.at);
        b.transpose_to(&mut w.bt);
        // (4.25)-(4.27): g, G, H
        // q_x = l_x + Aᵀ s, q_u = l_u + Bᵀ s
        w.at.mul_to(&w.s_vec, &mut w.vx);
        w.d.lx.add_to(&w.vx, &mut w.qx);
        w.bt.mul_to(&w.s_vec, &mut w.vu);
        w.d.lu.add_to(&w.vu, &mut w.qu);
        // Q_xx = l_xx + Aᵀ S A, Q_uu = l_uu + Bᵀ S B, Q_ux = l_ux + Bᵀ S A
        mat_mul(&w.at, &w.sa, &mut w.mxx);
        w.d.lxx.add_to(&w.mxx, &mut w.qxx);
        mat_mul(&w.bt, &w.sb, &mut w.muu);
        w.d.luu.add_to(&w.muu, &mut w.quu);
        mat_mul(&w.bt, &w.sa, &mut w.mux);
        w.d.lux.add_to(&w.mux, &mut w.qux);
        w.h_mu.copy_from(&w.quu);
        for j in 0..nu {
            w.h_mu[(j, j)] += mu;
        }
        symmetrize(&w.h_mu, &mut w.h);
        // nalgebra's Cholesky::new, which drops its matrix where it fails: the same
        // factorization, with H positive definite iff every pivot is (sqrt > 0)
        let mut factor = w.chol.take().unwrap_or_else(|| DMatrix::zeros(nu, nu));
        factor.copy_from(&w.h);
        let chol = Cholesky::new_unchecked(factor);
        if !(0..nu).all(|j| chol.l_dirty()[(j, j)] > 0.0) {
            w.chol = Some(chol.unpack_dirty());
            return Ok(false);
        }
        // (4.28), (4.29)
        w.kff.copy_from(&w.qu);
        chol.solve_mut(&mut w.kff);
        w.kff.neg_mut();
        w.kfb.copy_from(&w.qux);
        chol.solve_mut(&mut w.kfb);
        w.kfb.neg_mut();
        w.chol = Some(chol.unpack_dirty());
        if let Some(bounds) = &opts.bounds {
            bounds.lower.sub_to(&r.u[i], &mut w.lo);
            bounds.upper.sub_to(&r.u[i], &mut w.hi);
            constrain_stage(
                &w.h,
                &w.qu,
                &w.qux,
                (&w.lo, &w.hi),
                &mut w.kff,
                &mut w.kfb,
                &mut w.boxed,
            )?;
        }
        // first-order section constraints on x_{i+1}: ∂g/∂x B δu ≤ -g
        let rows: Vec<(DVector<f64>, f64)> = constraints
            .iter()
            .filter_map(|c| c.eval(i + 1, &r.x[i + 1]))
            .map(|(g, dg)| (b.transpose() * dg, -g))
            .collect();
        if !rows.is_empty() {
            constrain_section(
                &w.h,
                &w.qu,
                &w.qux,
                &r.u[i],
                opts.bounds.as_ref(),
                &rows,
                &mut w.kff,
                &mut w.kfb,
            )?;
        }
        // (4.30): S = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K, symmetrized
        w.kfb.transpose_to(&mut w.kt);
        mat_mul(&w.kt, &w.quu, &mut w.kt_quu);
        mat_mul(&w.kt_quu, &w.kfb, &mut w.t2);
        mat_mul(&w.kt, &w.qux, &mut w.t3);
        w.qux.transpose_to(&mut w.quxt);
        mat_mul(&w.quxt, &w.kfb, &mut w.t4);
        w.qxx.add_to(&w.t2, &mut w.mxx);
        w.mxx += &w.t3;
        w.mxx += &w.t4;
        symmetrize(&w.mxx, &mut w.s_mat);
        // (4.31): s = q_x + Kᵀ Q_uu k + Kᵀ q_u + Q_uxᵀ k
        w.kt_quu.mul_to(&w.kff, &mut w.v2);
        w.kt.mul_to(&w.qu, &mut w.v3);
        w.quxt.mul_to(&w.kff, &mut w.v4);
        w.qx.add_to(&w.v2, &mut w.s_vec);
        w.s_vec += &w.v3;
        w.s_vec += &w.v4;
        uff_norm = uff_norm.max(w.kff.norm());
        w.quu.mul_to(&w.kff, &mut w.vu);
        expected += w.kff.dot(&w.qu) + 0.5 * w.kff.dot(&w.vu);
        g.uff[i].copy_from(&w.kff);
        g.k[i].copy_from(&w.kfb);
    }
    g.uff_norm = uff_norm;
    g.expected = expected;
    Ok(true)
}

/// App. A.1: where u + u_ff leaves the box, minimize the stage model ½ δᵀ H δ + gᵀ δ over
/// lo = lower - u ≤ δ ≤ hi = upper - u ([`box_qp`]); zero the gains of the controls that end at
/// a bound and solve the free ones' gains on the reduced H. Allocates nothing unless the box QP
/// has to fall back on clarabel.
fn constrain_stage(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    gx: &DMatrix<f64>,
    (lo, hi): (&DVector<f64>, &DVector<f64>),
    kff: &mut DVector<f64>,
    kfb: &mut DMatrix<f64>,
    bs: &mut BoxScratch,
) -> Result<(), PlanError> {
    let m = g.len();
    let tol = 1e-12;
    let inside = (0..m).all(|j| kff[j] >= lo[j] - tol && kff[j] <= hi[j] + tol);
    if inside {
        return Ok(());
    }
    box_qp(h, g, lo, hi, bs)?;
    let delta = &bs.delta;
    for j in 0..m {
        bs.active[j] = delta[j] <= lo[j] + 1e-7 * (1.0 + lo[j].abs())
            || delta[j] >= hi[j] - 1e-7 * (1.0 + hi[j].abs());
        // the QP's answer, snapped into the box
        kff[j] = delta[j].clamp(lo[j], hi[j]);
    }
    bs.free.clear();
    bs.free.extend((0..m).filter(|&j| !bs.active[j]));
    kfb.fill(0.0);
    let (k, nx) = (bs.free.len(), gx.ncols());
    if k > 0 {
        for c in 0..nx {
            for (a, &j) in bs.free.iter().enumerate() {
                bs.rhs[a + c * k] = gx[(j, c)];
            }
        }
        if solve_free(h, &bs.free, &mut bs.factor, &mut bs.rhs[..k * nx], nx) {
            for c in 0..nx {
                for (a, &j) in bs.free.iter().enumerate() {
                    kfb[(j, c)] = -bs.rhs[a + c * k];
                }
            }
        }
    }
    Ok(())
}

/// Solves H_FF X = R for the free block F of the symmetric H, in place: `rhs` holds R's
/// `cols` columns of |F| entries each, column-major; `factor` (|F|² at least) is the Cholesky
/// factor's scratch. `false` (and `rhs` undefined) when H_FF is not positive definite.
fn solve_free(
    h: &DMatrix<f64>,
    free: &[usize],
    factor: &mut [f64],
    rhs: &mut [f64],
    cols: usize,
) -> bool {
    let k = free.len();
    let l = factor;
    for j in 0..k {
        let mut d = h[(free[j], free[j])];
        for p in 0..j {
            d -= l[j + p * k] * l[j + p * k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        l[j + j * k] = d;
        for i in j + 1..k {
            let mut s = h[(free[i], free[j])];
            for p in 0..j {
                s -= l[i + p * k] * l[j + p * k];
            }
            l[i + j * k] = s / d;
        }
    }
    for c in 0..cols {
        let b = &mut rhs[c * k..(c + 1) * k];
        // L y = b, then Lᵀ x = y
        for i in 0..k {
            let mut s = b[i];
            for p in 0..i {
                s -= l[i + p * k] * b[p];
            }
            b[i] = s / l[i + i * k];
        }
        for i in (0..k).rev() {
            let mut s = b[i];
            for p in i + 1..k {
                s -= l[p + i * k] * b[p];
            }
            b[i] = s / l[i + i * k];
        }
    }
    true
}

/// How many active-set changes [`box_qp`] makes before it leaves the problem to clarabel.
fn box_qp_changes(m: usize) -> usize {
    4 * m + 8
}

/// min ½ δᵀ H δ + gᵀ δ over lo ≤ δ ≤ hi (H symmetric positive definite), into `bs.delta`, by a
/// primal active-set method: the free controls' Newton step on the reduced H with the others at
/// their bounds; free controls that leave the box are put on the bound they crossed, and once
/// none does, a bound whose multiplier has the wrong sign is released, until none has. The
/// problem is small (n_u controls) and strictly convex, so this ends at the exact minimizer
/// (bounded controls exactly at their bound), allocating nothing. Should it not settle within
/// [`box_qp_changes`] steps (or the reduced H not factor), clarabel solves the problem
/// ([`box_qp_clarabel`]). Until stop 37 clarabel solved every stage QP (the active set was its
/// fallback); the two agree to clarabel's tolerance (`slq/tests.rs`), and dropping it from the
/// SLQ iterations is what makes them allocation-free (`planner/tests/no_alloc.rs`).
pub(super) fn box_qp(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    bs: &mut BoxScratch,
) -> Result<(), PlanError> {
    let m = g.len();
    bs.at.fill(0);
    bs.delta.fill(0.0);
    for _ in 0..box_qp_changes(m) {
        let x = &mut bs.delta;
        for j in 0..m {
            match bs.at[j] {
                -1 => x[j] = lo[j],
                1 => x[j] = hi[j],
                _ => {}
            }
        }
        bs.free.clear();
        bs.free.extend((0..m).filter(|&j| bs.at[j] == 0));
        let k = bs.free.len();
        if k > 0 {
            for (a, &i) in bs.free.iter().enumerate() {
                let mut r = -g[i];
                for j in 0..m {
                    if bs.at[j] != 0 {
                        r -= h[(i, j)] * x[j];
                    }
                }
                bs.rhs[a] = r;
            }
            if !solve_free(h, &bs.free, &mut bs.factor, &mut bs.rhs[..k], 1) {
                return box_qp_clarabel(h, g, lo, hi, bs);
            }
            for (a, &i) in bs.free.iter().enumerate() {
                x[i] = bs.rhs[a];
            }
        }
        let mut changed = false;
        for j in 0..m {
            if bs.at[j] == 0 && (x[j] < lo[j] || x[j] > hi[j]) {
                bs.at[j] = if x[j] < lo[j] { -1 } else { 1 };
                changed = true;
            }
        }
        if changed {
            continue;
        }
        // release a bound whose multiplier has the wrong sign (beyond rounding)
        let wrong = (0..m).find(|&j| {
            if bs.at[j] == 0 {
                return false;
            }
            let (mut grad, mut scale) = (g[j], g[j].abs());
            for c in 0..m {
                grad += h[(j, c)] * x[c];
                scale += (h[(j, c)] * x[c]).abs();
            }
            let tol = 1e-12 * scale;
            (bs.at[j] == -1 && grad < -tol) || (bs.at[j] == 1 && grad > tol)
        });
        match wrong {
            Some(j) => bs.at[j] = 0,
            None => return Ok(()),
        }
    }
    box_qp_clarabel(h, g, lo, hi, bs)
}

/// [`box_qp`] by clarabel, on the problem scaled to a unit diagonal (the controls mix impulses
/// in N s with gains in N m/rad). Should clarabel stop short, the active set's last iterate,
/// clamped into the box, is kept.
pub(super) fn box_qp_clarabel(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    bs: &mut BoxScratch,
) -> Result<(), PlanError> {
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
        Ok(z) => bs.delta.copy_from(&z.component_mul(&d)),
        Err(qp::QpError::Failed(_)) => {
            for j in 0..m {
                bs.delta[j] = bs.delta[j].clamp(lo[j], hi[j]);
            }
        }
        Err(e) => return Err(e.into()),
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
