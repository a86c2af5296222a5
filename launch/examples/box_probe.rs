//! Probe the 5-link at a box (issue 11's box stops): why the seeder's candidates do not get onto
//! a 4-5 cm box, and which do.
//!
//! - `box_probe grid H,H,.. LEN [N]`: from the gait with the stance foot at 0 and a box of height
//!   H and length LEN whose face lies D = 0.5..1.6 m ahead, the seeder (`seed_horizon`, N new
//!   steps, default 5) on the planner's walker; prints per probe whether a seed exists, its
//!   footholds, controls, rollouts and time.
//! - `box_probe family H LEN D`: walk the nominal controls from the gait until the next step
//!   would land within 0.25 m of the face, then try every control of a family at that step (the
//!   step onto the box) and at the step before it, each followed by nominal steps; classify every
//!   step's outcome (short of the box, on the face, on the edge margin, on the box, past it, or
//!   the fall) and print the energy, the capture margin, the swing foot's height over the face
//!   and the hip's slowest forward speed.
//! - `box_probe course FILE x1,..,x10 u1,..,u6 [N]`: from a recorded touchdown x_n, u_n: the
//!   physics predicts x_{n+1}, the seeder seeds N steps from it as `Mpc::replan` does.

use anyhow::{Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{step, trajectory, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind, Terrain, Walker};
use footfall_planner::seed::{
    candidates_for, capture_margin, local_energy, seed_horizon, SeedSettings,
};
use std::time::Instant;

fn parse(s: &str) -> Vec<f64> {
    s.split(',').map(|v| v.trim().parse().unwrap()).collect()
}

fn box_terrain(h: f64, len: f64, face: f64) -> Terrain {
    let text = format!(
        "profile = [[-2.0, 0.0], [{face}, 0.0], [{face}, {h}], [{e}, {h}], [{e}, 0.0], [20.0, 0.0]]\n",
        e = face + len
    );
    Terrain::from_toml_str(&text).unwrap()
}

fn r3(v: &[f64]) -> Vec<f64> {
    v.iter().map(|a| (a * 1000.0).round() / 1000.0).collect()
}

/// What one step did: outcome text, foothold (NaN on a fall).
struct StepInfo {
    text: String,
    x_next: Option<Vec<f64>>,
}

/// One step with details: the swing foot's height where it crosses the box face, the hip's
/// slowest forward speed after the first 50 ms, the hip's lowest height above its stance foot.
fn describe(w: &AnyWalker, x: &[f64], u: &[f64], face: f64, len: f64, h: f64) -> StepInfo {
    let s = Settings::default();
    let ch = w.chain().clone();
    let mut z_at_face = f64::NAN;
    let mut prev_foot: Option<[f64; 2]> = None;
    let mut v_min = f64::INFINITY;
    let mut passed = false;
    let mut t_last = 0.0;
    let res = trajectory(w, x, u, &s.tol, &mut |t, q, _| {
        let foot = ch.end_effector(q.base, &q.phi[..5]);
        if let Some(p) = prev_foot {
            if p[0] < face && foot[0] >= face {
                let a = (face - p[0]) / (foot[0] - p[0]);
                z_at_face = p[1] + a * (foot[1] - p[1]);
            }
        }
        prev_foot = Some(foot);
        let hip = ch.joint(q.base, &q.phi[..5], 2);
        if hip[0] > q.base[0] {
            passed = true;
        }
        if t > 0.05 {
            // hip velocity: stance leg rates (links 0, 1)
            let mut v = 0.0;
            for b in 0..2 {
                v += -q.phi[b].cos() * q.dphi[b] * ch.links()[b].a;
            }
            v_min = v_min.min(v);
        }
        t_last = t;
    });
    let mut d = StepData::new(w);
    let full = step(w, &mut d, x, u, None, &s);
    let face_txt = if z_at_face.is_nan() {
        String::new()
    } else {
        format!(" foot@face {:+.3}", z_at_face - h)
    };
    match (res, full) {
        (Ok(_), Ok(_)) => {
            let xn = d.x_next.clone();
            let f = xn[0] + xn[1];
            let place = if f < face - 0.03 {
                format!("short {:.3}", face - f)
            } else if f < face {
                format!("NEAR-FACE {:.3}", face - f)
            } else if f < face + 0.002 {
                "FACE-STRIKE".into()
            } else if f < face + 0.03 {
                format!("EDGE {:.3}", f - face)
            } else if f < face + len - 0.03 {
                format!("on-box +{:.3}", f - face)
            } else if f < face + len + 0.03 {
                "FAR-EDGE".into()
            } else {
                format!("past +{:.3}", f - face - len)
            };
            let e = local_energy(w, &xn).unwrap_or(f64::NAN);
            let m = capture_margin(w, &xn, &footfall_model::gait::five_link_controls())
                .unwrap_or(f64::NAN);
            StepInfo {
                text: format!(
                    "f {f:.3} [{place}] E {e:.2} cap {m:+.2} t {:.3} vmin {v_min:.2}{face_txt}",
                    d.t_c
                ),
                x_next: Some(xn),
            }
        }
        (_, Err(e)) | (Err(e), _) => StepInfo {
            text: format!(
                "FALL {e} (t_last {t_last:.2}, hip passed {passed}, vmin {v_min:.2}){face_txt}"
            ),
            x_next: None,
        },
    }
}

fn family(u_nom: &[f64]) -> Vec<Vec<f64>> {
    let mut out = candidates_for(ModelKind::FiveLink, u_nom, false);
    // probes beyond the seeder's family: a bent swing leg at touchdown (the new stance knee
    // straightens on the box), harder torso gains
    for ls in [0.93, 0.9, 0.87, 0.85] {
        for ds in [0.0, -0.03, -0.06, -0.1, 0.03, 0.06] {
            let mut u = u_nom.to_vec();
            u[4] += ds;
            u[5] = ls;
            out.push(u);
        }
    }
    for kp3 in [3.0, 5.0] {
        let mut u = u_nom.to_vec();
        u[0] *= kp3;
        out.push(u);
    }
    out
}

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let s = Settings::default();
    let (w0, gait) = starting_gait(ModelKind::FiveLink, 0.0, &s)?;
    let planner0 = w0.with_planning_margins(true);
    let u_nom = gait.u.clone();
    // CLIMB=0: the seeder without its climbing candidates (main's)
    let climb = std::env::var("CLIMB").map_or(true, |v| v != "0");
    println!(
        "gait x {:?} u {:?} step {:.3} period {:.3}",
        r3(&gait.x),
        r3(&u_nom),
        gait.step_length_m,
        gait.period_s
    );
    match a.get(1).map(String::as_str) {
        Some("grid") => {
            let hs = parse(&a[2]);
            let len: f64 = a[3].parse()?;
            let n: usize = a.get(4).map(|v| v.parse().unwrap()).unwrap_or(5);
            let mut found = 0;
            let mut total = 0;
            let t_all = Instant::now();
            for &h in &hs {
                for k in 0..12 {
                    let face = 0.5 + 0.1 * k as f64;
                    let w = planner0.on(box_terrain(h, len, face));
                    let mut ss = SeedSettings::for_gait(&w, &gait);
                    ss.climb = climb;
                    let t0 = Instant::now();
                    let r = seed_horizon(&w, &gait.x, &[], n, &ss);
                    let dt = t0.elapsed().as_secs_f64();
                    total += 1;
                    match r {
                        Ok(seed) => {
                            found += 1;
                            let us: Vec<String> = seed
                                .u
                                .iter()
                                .map(|u| format!("{:.1}/{:.2}/{:.2}", u[0], u[4], u[5]))
                                .collect();
                            println!(
                                "h {h:.3} face {face:.1}: SEED {} rollouts {dt:.2} s f {:?} u {}",
                                seed.rollouts,
                                r3(&seed.footholds),
                                us.join(" ")
                            );
                        }
                        Err(e) => {
                            let t: String = e.to_string().chars().take(200).collect();
                            println!("h {h:.3} face {face:.1}: none {dt:.2} s: {t}");
                        }
                    }
                }
            }
            println!(
                "seeds for {found} of {total} probes in {:.1} s",
                t_all.elapsed().as_secs_f64()
            );
        }
        Some("family") => {
            let h: f64 = a[2].parse()?;
            let len: f64 = a[3].parse()?;
            let face: f64 = a[4].parse()?;
            let w = planner0.on(box_terrain(h, len, face));
            let mut d = StepData::new(&w);
            let mut x = gait.x.clone();
            let mut xs = vec![x.clone()];
            // walk nominal until the next nominal foothold is within 0.25 m of the face
            loop {
                step(&w, &mut d, &x, &u_nom, None, &s).context("nominal approach fell")?;
                let f = d.x_next[0] + d.x_next[1];
                if f > face - 0.25 {
                    break;
                }
                x = d.x_next.clone();
                xs.push(x.clone());
            }
            let n = xs.len();
            println!(
                "box step from stance {:.3} (face {face}, nominal foothold {:.3})",
                x[0] + x[1],
                d.x_next[0] + d.x_next[1]
            );
            let fam = family(&u_nom);
            for (label, start) in [("box step", n - 1), ("step before", n.saturating_sub(2))] {
                println!("== varying the {label}");
                for u in &fam {
                    let mut y = xs[start].clone();
                    let mut line = format!("u {:?}:", r3(&[u[0], u[4], u[5]]));
                    let mut ok = 0;
                    for k in 0..5 {
                        let uk = if k == 0 { u.as_slice() } else { &u_nom[..] };
                        let info = describe(&w, &y, uk, face, len, h);
                        line.push_str(&format!("\n    {k}: {}", info.text));
                        match info.x_next {
                            Some(v) => {
                                y = v;
                                ok += 1;
                            }
                            None => break,
                        }
                    }
                    println!("{line}\n    -> {ok} steps");
                }
            }
        }
        Some("course") => {
            let text = std::fs::read_to_string(&a[2]).context("course")?;
            let terrain = Terrain::from_toml_str(&text)?;
            let x = parse(&a[3]);
            let u = parse(&a[4]);
            let n: usize = a.get(5).map(|v| v.parse().unwrap()).unwrap_or(5);
            let phys = w0.with_planning_margins(false).on(terrain.clone());
            let w = planner0.on(terrain);
            let mut d = StepData::new(&phys);
            step(&phys, &mut d, &x, &u, None, &s)?;
            let x1 = d.x_next.clone();
            println!("x1 {:?} foothold {:.3}", r3(&x1), x1[0] + x1[1]);
            let mut ss = SeedSettings::for_gait(&w, &gait);
            ss.climb = climb;
            let t0 = Instant::now();
            match seed_horizon(&w, &x1, &[], n, &ss) {
                Ok(seed) => println!(
                    "SEED {} rollouts {:.2} s f {:?} u {:?}",
                    seed.rollouts,
                    t0.elapsed().as_secs_f64(),
                    r3(&seed.footholds),
                    seed.u.iter().map(|u| r3(u)).collect::<Vec<_>>()
                ),
                Err(e) => println!("none {:.2} s: {e}", t0.elapsed().as_secs_f64()),
            }
        }
        _ => anyhow::bail!("usage: box_probe grid|family|course ..."),
    }
    Ok(())
}
