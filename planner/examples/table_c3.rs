//! Table C.3 (the CGW's curve of capture under policy U) against the curve each reading of the
//! thesis defines: the hip law (computed torque, or (6.2) as printed), what E_[n-1] is (kinetic,
//! or total from the stance foot) and how capture is judged (the stance angle, or Fig 6.2's
//! reduced model at the post-impact state or once the leg is at its nominal step length).
//!
//! ```text
//! cargo run --release -p footfall-planner --example table_c3 -- [GRID [KP2 KD2]]
//! ```
//!
//! GRID defaults to 9, K_p2 and K_d2 to policy U's defaults (100 s⁻², 20 s⁻¹).

use footfall_planner::curves::cgw::{
    table_c3_readings, table_c3_total_energy_reach, CGW_STEP_TARGET,
};
use footfall_planner::curves::serial_map;
use footfall_planner::energy_cgw::default_policy;

fn arg<T: std::str::FromStr>(i: usize, what: &str, default: T) -> T {
    match std::env::args().nth(i) {
        None => default,
        Some(a) => a.parse().unwrap_or_else(|_| {
            eprintln!("{what} must be a number, got `{a}`");
            std::process::exit(2)
        }),
    }
}

fn main() {
    let grid: usize = arg(1, "GRID (points per input)", 9);
    let mut policy = default_policy(CGW_STEP_TARGET);
    policy.kp2 = arg(2, "KP2 (1/s²)", policy.kp2);
    policy.kd2 = arg(3, "KD2 (1/s)", policy.kd2);
    println!(
        "policy U: K_p2 {} s⁻², K_d2 {} s⁻¹, x_step^d {} m",
        policy.kp2, policy.kd2, policy.step_target
    );
    let t0 = std::time::Instant::now();
    let rows = table_c3_readings(policy, grid, &serial_map, &|_| {}).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    println!(
        "Table C.3 vs the exact curve on a {grid} × {grid} grid over μ ± 1σ ({:.0} s)",
        t0.elapsed().as_secs_f64()
    );
    println!("law              energy   test             roots  printed max/rms (m)  transposed max/rms (m)  exact at μ (m)  span (m)");
    for r in &rows {
        println!(
            "{:16} {:8} {:16} {:>5}  {:>8.3} / {:<8.3}  {:>8.3} / {:<8.3}      {:>10}  {:.3}-{:.3}",
            format!("{:?}", r.law),
            format!("{:?}", r.reading.energy),
            format!("{:?}", r.reading.test),
            r.points_with_root,
            r.printed_max_m,
            r.printed_rms_m,
            r.transposed_max_m,
            r.transposed_rms_m,
            r.at_table_mean_m.map_or("-".into(), |v| format!("{v:.4}")),
            r.span_m[0],
            r.span_m[1]
        );
    }
    let reach = table_c3_total_energy_reach(grid).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    for (name, (ok, of, deficit)) in ["printed", "transposed"].iter().zip(reach) {
        println!(
            "total-energy reading, table {name}: {ok} of {of} of the table's own points are states of the walker \
             (E_[n-1] ≥ 𝒰⁻ at the table's Δx); min 𝒰⁻ - E_[n-1] {deficit:.1} J"
        );
    }
}
