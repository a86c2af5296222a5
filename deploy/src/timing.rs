//! The one timing loop of `footfall bench jacobians` and `footfall bench plan`: untimed warm-up
//! runs, then the wall time of every timed run, and their median.

use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::ProgressBar;

/// `warmup` untimed runs of `f`, then `n` timed ones (one tick of `pb` each); the wall times, s,
/// and the last result.
pub fn timed<T>(
    warmup: usize,
    n: usize,
    pb: &ProgressBar,
    mut f: impl FnMut() -> Result<T>,
) -> Result<(Vec<f64>, T)> {
    for _ in 0..warmup {
        f()?;
        pb.inc(1);
    }
    let mut times = Vec::with_capacity(n);
    let mut last = None;
    for _ in 0..n {
        let start = Instant::now();
        let out = f()?;
        times.push(start.elapsed().as_secs_f64());
        last = Some(out);
        pb.inc(1);
    }
    Ok((times, last.context("no samples")?))
}

/// The median, NaN of none.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
