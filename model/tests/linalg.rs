//! The small Cholesky routines: the size-specialized copies and the many-column solve agree to
//! the bit with the one-column solve, and they solve the system.

use footfall_model::linalg::{cholesky_in_place, cholesky_solve, cholesky_solve_rows};

/// An SPD n × n matrix with entries of mixed size (row-major), and a deterministic right side.
fn spd(n: usize, seed: u64) -> Vec<f64> {
    let mut x = seed;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let g: Vec<f64> = (0..n * n).map(|_| next()).collect();
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = (0..n).map(|l| g[i * n + l] * g[j * n + l]).sum::<f64>();
        }
        a[i * n + i] += 0.1 * (i + 1) as f64;
    }
    a
}

#[test]
fn many_column_solves_match_one_column_solves_bit_for_bit_and_solve() {
    for n in 1..=8 {
        for cols in [1, 2, 4, 5, 6, 7, 10] {
            let a = spd(n, (n * 31 + cols) as u64);
            let mut l = a.clone();
            cholesky_in_place(&mut l, n);
            let b: Vec<f64> = (0..n * cols)
                .map(|i| ((i * 7919) % 13) as f64 - 6.0 + 0.01 * i as f64)
                .collect();
            let mut x = b.clone();
            cholesky_solve_rows(&l, n, &mut x, cols);
            for j in 0..cols {
                let mut col: Vec<f64> = (0..n).map(|i| b[i * cols + j]).collect();
                cholesky_solve(&l, n, &mut col);
                for i in 0..n {
                    assert_eq!(
                        x[i * cols + j].to_bits(),
                        col[i].to_bits(),
                        "n {n} cols {cols}: entry ({i}, {j})"
                    );
                }
                // A x = b
                for i in 0..n {
                    let ax: f64 = (0..n).map(|m| a[i * n + m] * col[m]).sum();
                    let bi = b[i * cols + j];
                    assert!(
                        (ax - bi).abs() < 1e-9 * (1.0 + bi.abs()),
                        "n {n}: residual {ax} vs {bi}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_factor_reproduces_the_matrix() {
    for n in 1..=8 {
        let a = spd(n, n as u64);
        let mut l = a.clone();
        cholesky_in_place(&mut l, n);
        for i in 0..n {
            for j in 0..=i {
                let v: f64 = (0..=j).map(|m| l[i * n + m] * l[j * n + m]).sum();
                assert!((v - a[i * n + j]).abs() < 1e-12, "n {n} ({i}, {j})");
            }
        }
    }
}
