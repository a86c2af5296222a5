//! The planner's curve grids on threads: a [`footfall_planner::curves::GridMap`] that spreads the points over up to
//! `max_threads` scoped threads (the planner, an algorithm crate, starts none itself), what
//! `footfall curves` passes to `footfall_planner::curves`.

use footfall_planner::curves::PointFn;

/// Evaluate a grid on up to `max_threads` threads (at most the machine's), in the points'
/// order, calling `tick` after each point. A chunk whose thread panicked gives `None` for
/// each of its points.
pub fn threaded_map<T: Fn() + Sync>(
    max_threads: usize,
    tick: T,
) -> impl Fn(&[(f64, f64)], PointFn) -> Vec<Option<f64>> {
    move |points, f| {
        let threads = std::thread::available_parallelism()
            .map(|t| t.get())
            .unwrap_or(1)
            .clamp(1, max_threads.max(1));
        let chunk = points.len().div_ceil(threads).max(1);
        let tick = &tick;
        std::thread::scope(|scope| {
            let handles: Vec<_> = points
                .chunks(chunk)
                .map(|part| {
                    let h = scope.spawn(move || {
                        part.iter()
                            .map(|&(a, b)| {
                                let r = f(a, b);
                                tick();
                                r
                            })
                            .collect::<Vec<_>>()
                    });
                    (part.len(), h)
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|(n, h)| h.join().unwrap_or_else(|_| vec![None; n]))
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_planner::curves::serial_map;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn gives_the_serial_results_in_order_and_ticks_per_point() {
        let points: Vec<(f64, f64)> = (0..37).map(|i| (i as f64, 0.5 * i as f64)).collect();
        let f = |a: f64, b: f64| (a > 3.0).then_some(a * b);
        let ticks = AtomicUsize::new(0);
        let map = threaded_map(2, || {
            ticks.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(map(&points, &f), serial_map(&points, &f));
        assert_eq!(ticks.load(Ordering::Relaxed), points.len());
        assert!(map(&[], &f).is_empty());
        // a point that panics loses its chunk, not the order of the others
        let g = |a: f64, _: f64| if a == 0.0 { panic!("at 0") } else { Some(a) };
        let out = map(&points[..4], &g);
        assert_eq!(out.len(), 4);
        assert_eq!(out[0], None);
    }
}
