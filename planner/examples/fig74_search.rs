//! The search that found `footfall gap --thesis`'s terrain ([`footfall_planner::gap::THESIS_SLOPE`]
//! and [`footfall_planner::gap::THESIS_GAP`]): a grid over the slope, the near lip and the gap's
//! width, walked with [`walk_gap`] from 10.5 J, keeping the walks with the thesis' 7 accumulating
//! steps and crossing at step 9, ranked by the distance of the crossing's energies (E⁻ before it,
//! E⁺ after it) from Fig 7.4's (14.5 J, 10.05 J).
//!
//! ```text
//! cargo run --release -p footfall-planner --example fig74_search -- \
//!     SLOPE0_DEG SLOPE1_DEG DSLOPE_DEG X0_0 X0_1 DX0 W0 W1 DW [TOP]
//! cargo run --release -p footfall-planner --example fig74_search -- 4 25 1 1 4 0.25 0.3 1.75 0.05
//! cargo run --release -p footfall-planner --example fig74_search -- 14 18 0.25 3 4.5 0.05 0.8 1.2 0.01
//! ```

use footfall_planner::gap::{walk_gap, DEFAULT_ENERGY, THESIS};

/// `a, a + d, ..., b` (b included up to rounding).
fn range(a: f64, b: f64, d: f64) -> impl Iterator<Item = f64> {
    let n = ((b - a) / d + 1e-9).floor() as usize;
    (0..=n).map(move |i| a + d * i as f64)
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("the arguments are numbers"))
        .collect();
    if args.len() < 9 {
        eprintln!(
            "usage: fig74_search SLOPE0_DEG SLOPE1_DEG DSLOPE_DEG X0_0 X0_1 DX0 W0 W1 DW [TOP]"
        );
        std::process::exit(2);
    }
    let top = args.get(9).map_or(15, |&t| t as usize);
    let t0 = std::time::Instant::now();
    let (mut walks, mut hits) = (0usize, vec![]);
    for slope in range(args[0], args[1], args[2]) {
        for x0 in range(args[3], args[4], args[5]) {
            for w in range(args[6], args[7], args[8]) {
                walks += 1;
                let Ok(r) = walk_gap(slope.to_radians(), [x0, x0 + w], DEFAULT_ENERGY) else {
                    continue;
                };
                let c = &r.crossing;
                let (Some(k), Some(after)) = (c.crossing_step, c.energy_after_j) else {
                    continue;
                };
                if r.accumulate_steps != THESIS.accumulate_steps || k != THESIS.crossing_step {
                    continue;
                }
                let before = c.steps[k - 1].energy_j;
                let e_thesis = THESIS.energy_after_j + THESIS.energy_lost_j;
                let score = (before - e_thesis).hypot(after - THESIS.energy_after_j);
                hits.push((score, slope, x0, w, before, after));
            }
        }
    }
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!(
        "{walks} walks, {} with 7 accumulating steps and the crossing at step 9, in {:.1} s",
        hits.len(),
        t0.elapsed().as_secs_f64()
    );
    println!("distance_J  slope_deg  gap_m            E-_cross_J  lost_J  E+_after_J");
    for (score, slope, x0, w, before, after) in hits.into_iter().take(top) {
        println!(
            "{score:10.4}  {slope:9.3}  [{x0:.3}, {:.3}]  {before:10.3}  {:6.3}  {after:10.3}",
            x0 + w,
            before - after
        );
    }
}
