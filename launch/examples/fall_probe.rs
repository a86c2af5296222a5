//! Probe a failed CGW walk (issue 11): for the last touchdowns of a recording, the measured x_n
//! and executed u_n against the plan's x*_n and u*_n, each rolled out through the physics, the
//! planning walker and the sim's world (1 ms zero-order-hold hip PD) on the true course, with the
//! swing foot's lowest clearance over the (true) gaps, the slowest hip, the lowest hip and the
//! touchdown's approach; then the same from perturbed measured states; then the true state
//! (`sim/truth`) of the last step.
//!
//! `fall_probe DIR/walk.mcap DIR/course.toml [last_k]`

use anyhow::{Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::models::clearance;
use footfall_model::poincare::{trajectory, Settings};
use footfall_model::terrain::Ground;
use footfall_model::{AnyWalker, FullState, ModelKind, Terrain, Walker};
use footfall_msgs::{decode, Impact, PlanMsg, SimTruth, Topic};
use footfall_sim::{Advance, World};

/// What one rollout did.
#[derive(Default)]
struct Profile {
    /// Lowest swing foot height above a true gap's lip, and where (foot x - stance x).
    gap_clear: Option<(f64, f64)>,
    v_min: f64,
    hip_min: f64,
    approach: f64,
    foothold: f64,
    x_next: Vec<f64>,
    energy: f64,
    outcome: String,
    /// The farthest ahead of the stance foot the swing foot was under the ground (a scuff), m.
    below_max: f64,
    /// The lowest clearance of the swing foot over the gaps widened as the planner does, and where.
    wide_clear: Option<(f64, f64)>,
}

fn observe(w: &AnyWalker, q: &FullState<f64>, p: &mut Profile) {
    let ch = w.chain();
    let foot = ch.end_effector(q.base, &q.phi[..2]);
    let hip = ch.joint(q.base, &q.phi[..2], 1);
    let t = w.terrain();
    if let Ground::Gap { lip_z, .. } = t.ground(foot[0]) {
        let c = foot[1] - lip_z;
        if p.gap_clear.is_none_or(|(m, _)| c < m) {
            p.gap_clear = Some((c, foot[0] - q.base[0]));
        }
    }
    if let Ground::Gap { lip_z, .. } =
        footfall_planner::mpc::widen_gaps(t.clone(), 0.05).ground(foot[0])
    {
        let c = foot[1] - lip_z;
        if p.wide_clear.is_none_or(|(m, _)| c < m) {
            p.wide_clear = Some((c, foot[0] - q.base[0]));
        }
    }
    if clearance(t, foot) < 0.0 {
        p.below_max = p.below_max.max(foot[0] - q.base[0]);
    }
    p.v_min = p.v_min.min(-q.phi[0].cos() * q.dphi[0]);
    p.hip_min = p.hip_min.min(clearance(t, hip));
    if let AnyWalker::Cgw(c) = w {
        p.approach = c.foot_approach(q);
    }
}

fn model_roll(w: &AnyWalker, x: &[f64], u: &[f64]) -> Profile {
    let mut p = Profile {
        v_min: f64::INFINITY,
        hip_min: f64::INFINITY,
        below_max: f64::NEG_INFINITY,
        ..Profile::default()
    };
    let s = Settings::default();
    let r = trajectory(w, x, u, &s.tol, &mut |_, q, _| observe(w, q, &mut p));
    match r {
        Ok(d) => {
            p.foothold = d.x_next[0] + d.x_next[1];
            p.x_next = d.x_next.clone();
            p.energy = footfall_planner::seed::local_energy(w, &d.x_next).unwrap_or(f64::NAN);
            p.outcome = format!(
                "lands {:.3} E {:.2} x {:?}",
                p.foothold,
                p.energy,
                r4(&d.x_next)
            );
        }
        Err(e) => p.outcome = e.to_string(),
    }
    p
}

fn world_roll(w: &AnyWalker, x: &[f64], u: &[f64]) -> Profile {
    let mut p = Profile {
        v_min: f64::INFINITY,
        hip_min: f64::INFINITY,
        below_max: f64::NEG_INFINITY,
        ..Profile::default()
    };
    let mut world = match World::new(w.clone(), x, u) {
        Ok(v) => v,
        Err(e) => {
            p.outcome = e.to_string();
            return p;
        }
    };
    let mut f = vec![0.0; 2];
    for _ in 0..3000 {
        let q = *world.state();
        observe(w, &q, &mut p);
        w.control_force(
            world.time_since_impact(),
            &q.phi[..2],
            &q.dphi[..2],
            u,
            &mut f,
        );
        match world.advance(1e-3, &f) {
            Advance::Ran => {}
            Advance::Touchdown { .. } => {
                let xs = world.section_state(u);
                p.foothold = xs[0] + xs[1];
                p.energy = footfall_planner::seed::local_energy(w, &xs).unwrap_or(f64::NAN);
                p.outcome = format!("lands {:.3} E {:.2} x {:?}", p.foothold, p.energy, r4(&xs));
                p.x_next = xs;
                return p;
            }
            Advance::Stood { .. } => {
                p.outcome = "stood".into();
                return p;
            }
            Advance::Fell(f) => {
                p.outcome = format!("FELL {f}");
                return p;
            }
        }
    }
    p.outcome = "timeout".into();
    p
}

fn show(label: &str, p: &Profile) {
    let gap = p
        .gap_clear
        .map(|(c, at)| format!("gap clr {:+.1} mm at {:+.3}", c * 1e3, at))
        .unwrap_or_default();
    let wide = p
        .wide_clear
        .map(|(c, at)| format!("wide clr {:+.1} mm at {:+.3}", c * 1e3, at))
        .unwrap_or_default();
    println!(
        "    {label:<10} {:<90} vmin {:.3} hipmin {:.3} appr {:.3} scuff<{:.3} {gap} {wide}",
        p.outcome.chars().take(90).collect::<String>(),
        p.v_min,
        p.hip_min,
        p.approach,
        p.below_max
    );
}

fn r4(v: &[f64]) -> Vec<f64> {
    v.iter().map(|a| (a * 1e4).round() / 1e4).collect()
}

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let rec = footfall_recorder::read_recording(std::path::Path::new(&a[1]))
        .with_context(|| format!("reading {}", a[1]))?;
    let terrain = Terrain::from_toml_str(&std::fs::read_to_string(&a[2])?)?;
    let last_k: usize = a.get(3).map(|v| v.parse().unwrap()).unwrap_or(3);
    let (w0, _gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default())?;
    let phys = w0.with_planning_margins(false).on(terrain.clone());
    let marg = w0.with_planning_margins(true).on(terrain.clone());
    let (mut impacts, mut plans, mut truth) = (Vec::<Impact>::new(), Vec::new(), Vec::new());
    for m in &rec.messages {
        match Topic::from_key(&m.topic) {
            Some(Topic::Impact) => impacts.extend(decode::<Impact>(&m.data).ok()),
            Some(Topic::Plan) => {
                if let Ok(p) = decode::<PlanMsg>(&m.data) {
                    plans.push((impacts.len(), p));
                }
            }
            Some(Topic::Truth) => truth.extend(decode::<SimTruth>(&m.data).ok()),
            _ => {}
        }
    }
    println!("gaps {:?}", terrain.gaps);
    let n_imp = impacts.len();
    for imp in impacts.iter().skip(n_imp.saturating_sub(last_k)) {
        let n = imp.step;
        println!(
            "impact {n} src {} x {:?} u {:?} foothold {:.3} E {:.2}",
            imp.source,
            r4(&imp.x),
            r4(&imp.u),
            imp.x[0] + imp.x[1],
            footfall_planner::seed::local_energy(&phys, &imp.x).unwrap_or(f64::NAN)
        );
        // the plan the controller executed: the last to arrive before this impact covering n
        let j = impacts.iter().position(|i| i.step == n).unwrap_or(0);
        let plan = plans.iter().rev().find(|(seen, p)| {
            *seen <= j && p.first_step <= n && n < p.first_step + p.footholds.len() as u64
        });
        if let Some((_, p)) = plan {
            let (nx, nu) = (p.nx as usize, p.nu as usize);
            let i = (n - p.first_step) as usize;
            let xs = &p.x[i * nx..(i + 1) * nx];
            let us = &p.u[i * nu..(i + 1) * nu];
            println!(
                "  plan first {} (from impact {}, {}) x* {:?} u* {:?} footholds {:?}",
                p.first_step,
                p.based_on_impact,
                p.status,
                r4(xs),
                r4(us),
                r4(&p.footholds)
            );
            let err: Vec<f64> = imp.x.iter().zip(xs).map(|(a, b)| a - b).collect();
            println!("  x - x* {:?}", r4(&err));
            show("plan/phys", &model_roll(&phys, xs, us));
            show("plan/marg", &model_roll(&marg, xs, us));
            show("meas,u*", &model_roll(&phys, &imp.x, us));
            show("x*,u_exec", &model_roll(&phys, xs, &imp.u));
        }
        show("meas/phys", &model_roll(&phys, &imp.x, &imp.u));
        show("meas/marg", &model_roll(&marg, &imp.x, &imp.u));
        show("meas/world", &world_roll(&phys, &imp.x, &imp.u));
        for (i, d) in [
            (2, 0.02),
            (2, -0.02),
            (3, 0.02),
            (3, -0.02),
            (0, 0.003),
            (0, -0.003),
        ] {
            let mut x = imp.x.clone();
            x[i] += d;
            show(&format!("x{i}{d:+}"), &model_roll(&phys, &x, &imp.u));
        }
    }
    // the last step's truth, every 50 ms
    if let Some(last) = truth.last() {
        let step = last.step;
        println!("truth of step {step}:");
        for (k, tr) in truth.iter().filter(|t| t.step == step).enumerate() {
            if k % 5 != 0 && !tr.fallen {
                continue;
            }
            let (p1, p2) = (tr.phi[0], tr.phi[1]);
            let foot = [
                tr.stance_x - p1.sin() - p2.sin(),
                tr.stance_z + p1.cos() + p2.cos(),
            ];
            println!(
                "  stance {:.3} hip ({:.3}, {:.3}) foot ({:.3}, {:+.4}) ground {:+.4} dphi {:?} fallen {}",
                tr.stance_x,
                tr.hip_x,
                tr.hip_z,
                foot[0],
                foot[1],
                terrain.height(foot[0]),
                r4(&tr.dphi),
                tr.fallen
            );
        }
    }
    Ok(())
}
