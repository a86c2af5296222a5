//! The one timing loop of the Jacobian and planner benchmarks ([`crate::bench_jacobians`],
//! [`crate::bench_plan`]): untimed warm-up runs, then the wall time of every timed run, and their
//! median.

use std::time::Instant;

use anyhow::{Context, Result};
use footfall_planner::curves::{OnProgress, Progress};

/// `warmup` untimed runs of `f`, then `n` timed ones (one `Advance(1)` of `on` each); the wall
/// times, s, and the last result.
pub fn timed<T>(
    warmup: usize,
    n: usize,
    on: OnProgress,
    mut f: impl FnMut() -> Result<T>,
) -> Result<(Vec<f64>, T)> {
    for _ in 0..warmup {
        f()?;
        on(Progress::Advance(1));
    }
    let mut times = Vec::with_capacity(n);
    let mut last = None;
    for _ in 0..n {
        let start = Instant::now();
        let out = f()?;
        times.push(start.elapsed().as_secs_f64());
        last = Some(out);
        on(Progress::Advance(1));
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
    fn every_run_is_timed_and_ticked() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let ticks = AtomicU64::new(0);
        let on = |p: Progress| {
            if let Progress::Advance(n) = p {
                ticks.fetch_add(n, Ordering::Relaxed);
            }
        };
        let mut calls = 0;
        let (times, last) = timed(2, 3, &on, || {
            calls += 1;
            Ok(calls)
        })
        .unwrap();
        assert_eq!((times.len(), last, calls), (3, 5, 5));
        assert_eq!(ticks.load(Ordering::Relaxed), 5);
        assert!(times.iter().all(|t| *t >= 0.0));
        let e = timed(0, 0, &|_| {}, || Ok(())).unwrap_err();
        assert!(e.to_string().contains("no samples"), "{e}");
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }
}
