//! Probe a CGW step's candidate controls (issue 11): from a recorded touchdown (x_n, u_n) on a
//! course, predict x_{n+1}, then for a grid of controls compare the planner's model with and
//! without the planning margins and the sim's world under a 1 ms zero-order-hold hip PD.
//!
//! `cand_probe COURSE.toml x1,x2,x3,x4 u1,..,u6 [steps_before]`

use anyhow::{Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{step, trajectory, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind, Terrain, Walker};
use footfall_sim::{Advance, World};

fn parse(s: &str) -> Vec<f64> {
    s.split(',').map(|v| v.trim().parse().unwrap()).collect()
}

/// Slowest hip, touchdown descent, min clearance ahead of min step, physical.
fn profile(w: &AnyWalker, x: &[f64], u: &[f64]) -> (f64, f64) {
    let s = Settings::default();
    let mut v_min = f64::INFINITY;
    let mut descent = f64::NAN;
    let _ = trajectory(w, x, u, &s.tol, &mut |_, q, _| {
        v_min = v_min.min(-q.phi[0].cos() * q.dphi[0]);
        if let AnyWalker::Cgw(c) = w {
            descent = c.foot_descent(q);
        }
    });
    (v_min, descent)
}

fn world_step(w: &AnyWalker, x: &[f64], u: &[f64]) -> Result<Vec<f64>, String> {
    let mut world = World::new(w.clone(), x, u).map_err(|e| e.to_string())?;
    let mut f = vec![0.0; 2];
    for _ in 0..3000 {
        let q = *world.state();
        w.control_force(
            world.time_since_impact(),
            &q.phi[..2],
            &q.dphi[..2],
            u,
            &mut f,
        );
        match world.advance(1e-3, &f) {
            Advance::Ran => {}
            Advance::Touchdown { .. } => return Ok(world.section_state(u)),
            Advance::Stood { .. } => return Err("stood".into()),
            Advance::Fell(f) => return Err(format!("fell {f:?}")),
        }
    }
    Err("timeout".into())
}

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&a[1]).context("course")?;
    let terrain = Terrain::from_toml_str(&text)?;
    let (w0, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default())?;
    let phys = w0.with_planning_margins(false).on(terrain.clone());
    let marg = w0.with_planning_margins(true).on(terrain);
    let s = Settings::default();
    let mut d = StepData::new(&phys);
    let mut x = parse(&a[2]);
    let u0 = parse(&a[3]);
    step(&phys, &mut d, &x, &u0, None, &s)?;
    x = d.x_next.clone();
    let extra: usize = a.get(4).map(|v| v.parse().unwrap()).unwrap_or(0);
    for _ in 0..extra {
        step(&phys, &mut d, &x, &gait.u, None, &s)?;
        x = d.x_next.clone();
    }
    println!("from x {:?} (foothold {:.3})", x, x[0] + x[1]);
    let un = gait.u.clone();
    let mut n_ok = 0;
    let only: Option<Vec<f64>> = a.get(5).map(|v| parse(v));
    for i1 in [0.0, 0.5, 1.0, 1.5, 2.25, 3.0, 4.0] {
        for f2 in [1.2, 1.0, 0.8, 0.6, 0.4, 0.2] {
            for g in [
                [0.0, 0.0, 0.0, 0.0],
                [30.0, 30.0, 3.0, 3.0],
                [100.0, 100.0, 10.0, 10.0],
                [300.0, 300.0, 30.0, 30.0],
                [0.0, 100.0, 0.0, 10.0],
                [0.0, 300.0, 0.0, 30.0],
                [100.0, 0.0, 10.0, 0.0],
                [0.0, 0.0, 0.0, 10.0],
                [0.0, 30.0, 0.0, 10.0],
            ] {
                let mut u = vec![i1, un[1] * f2, g[0], g[1], g[2], g[3]];
                if let Some(o) = &only {
                    if i1 != 0.0 || f2 != 1.2 || g[0] != 0.0 || g[1] != 0.0 || g[3] != 0.0 {
                        continue;
                    }
                    u = o.clone();
                }
                let p = step(&phys, &mut d, &x, &u, None, &s).map(|_| d.x_next.clone());
                let m = step(&marg, &mut d, &x, &u, None, &s).map(|_| d.x_next.clone());
                let wd = world_step(&phys, &x, &u);
                let shifted = |dz: f64| {
                    let mut t = phys.terrain().clone();
                    let xs = x[0] + 0.1;
                    let h = t.height(xs);
                    let mut prof: Vec<[f64; 2]> =
                        t.profile.iter().copied().filter(|p| p[0] < xs).collect();
                    prof.push([xs, h]);
                    prof.push([xs, h + dz]);
                    prof.extend(
                        t.profile
                            .iter()
                            .filter(|p| p[0] > xs)
                            .map(|p| [p[0], p[1] + dz]),
                    );
                    t.profile = prof;
                    world_step(&phys.on(t), &x, &u)
                };
                let (wu, wl) = (shifted(0.003), shifted(-0.003));
                let (vmin, desc) = profile(&phys, &x, &u);
                // lookahead: 2 nominal steps from the model's touchdown, with margins
                let look = match &p {
                    Ok(xn) => {
                        let mut y = xn.clone();
                        let mut r = String::from("ok");
                        for k in 0..3 {
                            match step(&marg, &mut d, &y, &un, None, &s) {
                                Ok(_) => y = d.x_next.clone(),
                                Err(e) => {
                                    r = format!("L{k}: {e}");
                                    break;
                                }
                            }
                        }
                        let mut yp = xn.clone();
                        let mut rp = String::from("ok");
                        for k in 0..3 {
                            match step(&phys, &mut d, &yp, &un, None, &s) {
                                Ok(_) => yp = d.x_next.clone(),
                                Err(e) => {
                                    rp = format!("L{k}: {e}");
                                    break;
                                }
                            }
                        }
                        format!(
                            "marg-look {} | phys-look {}",
                            r.chars().take(70).collect::<String>(),
                            rp.chars().take(50).collect::<String>()
                        )
                    }
                    Err(_) => String::new(),
                };
                let f = |r: &Result<Vec<f64>, _>| match r {
                    Ok(v) => format!("{:.3}", v[0] + v[1]),
                    Err(_) => "FALL ".into(),
                };
                let wf = match &wd {
                    Ok(v) => format!("{:.3}", v[0] + v[1]),
                    Err(e) => format!("W:{}", e.chars().take(20).collect::<String>()),
                };
                let g = |r: &Result<Vec<f64>, String>| match r {
                    Ok(v) => format!("{:.3}", v[0] + v[1]),
                    Err(_) => "F".into(),
                };
                let wf = format!("{wf} [+3mm {} -3mm {}]", g(&wu), g(&wl));
                if p.is_ok() {
                    n_ok += 1;
                }
                let merr = match &m {
                    Ok(_) => "ok".to_string(),
                    Err(e) => e.to_string().chars().take(60).collect(),
                };
                println!(
                    "u {:?}: phys {} world {} vmin {:.3} desc {:.3} marg {} {}",
                    u.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>(),
                    f(&p),
                    wf,
                    vmin,
                    desc,
                    merr,
                    look
                );
            }
        }
    }
    println!("{n_ok} physical walks");
    Ok(())
}
