//! Small dense convex QPs through clarabel: min ½ zᵀ P z + qᵀ z subject to G z ≤ h.
//!
//! The planner's QPs are tiny (a polynomial fit, one stage's controls), so this wrapper takes
//! dense nalgebra data and builds clarabel's sparse upper-triangular form.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// Why a QP was not solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    #[error("QP data: {0}")]
    Data(String),
    #[error("QP infeasible: {0}")]
    Infeasible(String),
    #[error("QP solver stopped: {0}")]
    Failed(String),
}

fn csc(m: &DMatrix<f64>, upper_only: bool) -> CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..cols {
        for i in 0..rows {
            if upper_only && i > j {
                break;
            }
            let v = m[(i, j)];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

/// Solve min ½ zᵀ P z + qᵀ z s.t. G z ≤ h (P symmetric positive semidefinite).
pub fn solve(
    p: &DMatrix<f64>,
    q: &DVector<f64>,
    g: &DMatrix<f64>,
    h: &DVector<f64>,
) -> Result<DVector<f64>, QpError> {
    let n = q.len();
    if p.shape() != (n, n) || g.ncols() != n || g.nrows() != h.len() {
        return Err(QpError::Data(format!(
            "shapes P {:?}, q {}, G {:?}, h {}",
            p.shape(),
            n,
            g.shape(),
            h.len()
        )));
    }
    if p.iter()
        .chain(q.iter())
        .chain(g.iter())
        .chain(h.iter())
        .any(|v| !v.is_finite())
    {
        return Err(QpError::Data("non-finite entry".into()));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| QpError::Failed(format!("{e:?}")))?;
    let pm = csc(p, true);
    let gm = csc(g, false);
    let cones = [NonnegativeConeT(h.len())];
    let mut solver = DefaultSolver::new(&pm, q.as_slice(), &gm, h.as_slice(), &cones, settings)
        .map_err(|e| QpError::Data(format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Ok(DVector::from_vec(solver.solution.x.clone()))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(
            QpError::Infeasible("the constraints admit no solution".into()),
        ),
        s => Err(QpError::Failed(format!("{s:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_constrained_quadratic() {
        // min (z0 - 2)² + (z1 + 1)² s.t. z ≤ 1, z ≥ -0.5 → z = (1, -0.5)
        let p = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]);
        let q = DVector::from_vec(vec![-4.0, 2.0]);
        let g = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]);
        let h = DVector::from_vec(vec![1.0, 1.0, 0.5, 0.5]);
        let z = solve(&p, &q, &g, &h).unwrap();
        assert!(
            (z[0] - 1.0).abs() < 1e-7 && (z[1] + 0.5).abs() < 1e-7,
            "{z}"
        );
    }

    #[test]
    fn infeasible_and_bad_data_are_errors() {
        let p = DMatrix::identity(1, 1);
        let q = DVector::from_vec(vec![0.0]);
        let g = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let h = DVector::from_vec(vec![-1.0, -1.0]); // z ≤ -1 and z ≥ 1
        assert!(matches!(solve(&p, &q, &g, &h), Err(QpError::Infeasible(_))));
        let q = DVector::from_vec(vec![f64::NAN]);
        assert!(matches!(solve(&p, &q, &g, &h), Err(QpError::Data(_))));
    }
}
