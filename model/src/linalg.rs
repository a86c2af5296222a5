//! Small dense Cholesky factorizations and solves for the chain's mass matrix (k ≤
//! [`crate::MAX_LINKS`]) and the EKF's innovation covariance.
//!
//! The sizes that occur (2, 4, 5, 6) get their own copy of the loops with the size known at
//! compile time, so the loops unroll; every size does the same operations in the same order as
//! the plain loops, so results do not depend on which copy ran. [`cholesky_solve_rows`] solves
//! for several right-hand sides at once (the columns of a row-major matrix), each column with
//! the operations of [`cholesky_solve`], the inner loops along rows so that they vectorize.

/// In-place Cholesky factorization of an SPD row-major n×n matrix (lower triangle kept).
pub fn cholesky_in_place(a: &mut [f64], n: usize) {
    match n {
        2 => factor(a, 2),
        4 => factor(a, 4),
        5 => factor(a, 5),
        6 => factor(a, 6),
        _ => factor(a, n),
    }
}

/// Solve L Lᵀ x = b in place.
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    match n {
        2 => solve(l, 2, b),
        4 => solve(l, 4, b),
        5 => solve(l, 5, b),
        6 => solve(l, 6, b),
        _ => solve(l, n, b),
    }
}

/// Solve L Lᵀ X = B in place for the `cols` columns of the row-major n × cols matrix `b`.
/// Column j of the result is bit-identical to [`cholesky_solve`] of column j.
pub fn cholesky_solve_rows(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    match (n, cols) {
        (2, 2) => solve_rows(l, 2, b, 2),
        (5, 5) => solve_rows(l, 5, b, 5),
        (5, 6) => solve_rows(l, 5, b, 6),
        (6, 10) => solve_rows(l, 6, b, 10),
        _ => solve_rows(l, n, b, cols),
    }
}

#[inline(always)]
fn factor(a: &mut [f64], n: usize) {
    let a = &mut a[..n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.max(f64::MIN_POSITIVE).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
}

#[inline(always)]
fn solve(l: &[f64], n: usize, b: &mut [f64]) {
    let (l, b) = (&l[..n * n], &mut b[..n]);
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[inline(always)]
fn solve_rows(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    let (l, b) = (&l[..n * n], &mut b[..n * cols]);
    // forward: row i ← (row i - Σ_{k<i} l_ik row k) / l_ii, the k in ascending order
    for i in 0..n {
        let (done, rest) = b.split_at_mut(i * cols);
        let bi = &mut rest[..cols];
        for k in 0..i {
            let lik = l[i * n + k];
            for (v, w) in bi.iter_mut().zip(&done[k * cols..(k + 1) * cols]) {
                *v -= lik * w;
            }
        }
        let d = l[i * n + i];
        bi.iter_mut().for_each(|v| *v /= d);
    }
    // backward: row i ← (row i - Σ_{k>i} l_ki row k) / l_ii, the k in ascending order
    for i in (0..n).rev() {
        let (head, done) = b.split_at_mut((i + 1) * cols);
        let bi = &mut head[i * cols..];
        for k in i + 1..n {
            let lki = l[k * n + i];
            let off = (k - i - 1) * cols;
            for (v, w) in bi.iter_mut().zip(&done[off..off + cols]) {
                *v -= lki * w;
            }
        }
        let d = l[i * n + i];
        bi.iter_mut().for_each(|v| *v /= d);
    }
}
