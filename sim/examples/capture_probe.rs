//! Probe behind BENCHMARKS.md's "The 5-link's safe stop stands it up": the simulated 5-link
//! from its gait, the planner gone from touchdown 1, 2, 3, 4 or 7, a hip push at 0.2 s, over a
//! grid of capture settings; prints how many of the walks stand.
//! `cargo run --release -p footfall-sim --example capture_probe [v]` (v: every walk).
use footfall_controller::ControllerConfig;
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_sim::{Advance, SensorNoise, SimRobot, World};

#[allow(clippy::too_many_arguments)]
fn run(
    step: f64,
    catch: f64,
    kp3: f64,
    kp4: f64,
    kd3: f64,
    kd4: f64,
    push: f64,
    first: u64,
) -> String {
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let world = World::new(walker, &gait.x, &gait.u).unwrap();
    let mut cfg = ControllerConfig::default();
    cfg.capture.five_link_step = step;
    cfg.capture.five_link_kp3 = kp3;
    cfg.capture.five_link_kp4 = kp4;
    cfg.capture.five_link_catch_step = catch;
    cfg.capture.five_link_kd3 = kd3;
    cfg.capture.five_link_kd4 = kd4;
    let mut r = SimRobot::new(world, cfg, &gait.u, SensorNoise::zero(), 1);
    if push != 0.0 {
        r = r.with_pushes(&[[0.2, push]]);
    }
    let mut tds = Vec::new();
    r.controller_mut().set_planner_alive(first > 1);
    for _ in 0..20_000 {
        match r.tick(1e-3, |_| Ok::<(), ()>(())).unwrap() {
            Advance::Ran => {}
            Advance::Touchdown { .. } => {
                if tds.len() as u64 + 1 == first {
                    r.controller_mut().set_planner_alive(false);
                }
                let td = r.touchdown().unwrap();
                tds.push(
                    format!("{:?}", td.source)
                        .chars()
                        .take(4)
                        .collect::<String>(),
                );
                if tds.len() > 8 {
                    return format!("walks on {:?}", tds);
                }
            }
            Advance::Stood { t } => {
                return format!("STOOD t={t:.2} {:?} x={:.2}", tds, r.world().hip()[0])
            }
            Advance::Fell(f) => {
                let w = r.world();
                return format!(
                    "fell {f} {:?} hip ({:.2},{:.2}) stance {:.2} swing ({:.2},{:.2}) since impact {:.2}",
                    tds, w.hip()[0], w.hip()[1], w.stance_foot()[0], w.swing_foot()[0], w.swing_foot()[1], w.time_since_impact()
                );
            }
        }
    }
    format!("timeout {:?}", tds)
}

fn main() {
    let verbose = std::env::args().nth(1).is_some();
    for kd3 in [3.0, 6.0, 10.0] {
        for kd4 in [2.0, 4.0, 8.0] {
            for (kp3, kp4, catch) in [(20.0, 15.0, -0.3), (20.0, 20.0, -0.25)] {
                for step in [0.6, 0.65, 0.7] {
                    let mut line = String::new();
                    let mut ok = 0;
                    let mut n = 0;
                    for first in [1u64, 2, 3, 4, 7] {
                        for push in [-3.0, -1.5, 0.0, 1.5, 3.0, 9.0] {
                            let r = run(step, catch, kp3, kp4, kd3, kd4, push, first);
                            n += 1;
                            if r.starts_with("STOOD") {
                                ok += 1;
                            }
                            line += &format!("\n    first {first} push {push:+}: {r}");
                        }
                    }
                    println!("catch {catch:+.2} step {step:.2} kp3 {kp3} kp4 {kp4} kd3 {kd3} kd4 {kd4}: {ok}/{n} stood{}", if verbose { line } else { String::new() });
                }
            }
        }
    }
}
