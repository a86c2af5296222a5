//! Experiment: the 5-link's nominal gait with Table 7.2's inertias scaled, its peak joint
//! torques and rates (BENCHMARKS.md, "The 5-link on its actuators").
//!
//! `cargo run --release -p footfall-model --example gait_torques -- [SCALE ...]` (default 1,
//! 0.3, 0.1, 0.03, 0.01 times the table's j_i). Environment: `BARS=1` starts from the bars
//! reading instead of the table, `ACT=1` puts the thesis robot's actuators on the joints,
//! `U=kp3,kp4,kd3,kd4,l_step,l_swing` the controls, `KNEE=kp,kd[,bend,swing_time]` the knee
//! loops, `TRACE=1` prints the torques along the step. `over7` counts the integrator's samples
//! with |τ| ≥ 6.86 N·m (within 2 % of a 7 N·m peak) per joint.
use footfall_model::actuator::FiveLinkActuators;
use footfall_model::gait::{find_gait, five_link_controls, five_link_guess, settle, GaitSpec};
use footfall_model::models::five_link::{table_7_2, FiveLink};
use footfall_model::poincare::{trajectory, Settings};
use footfall_model::{Chain, Terrain, Walker};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let scales = if args.is_empty() {
        vec![1.0, 0.3, 0.1, 0.03, 0.01]
    } else {
        args
    };
    let settings = Settings::default();
    for s in scales {
        let mut links = if std::env::var("BARS").is_ok() {
            footfall_model::models::five_link::links(
                footfall_model::actuator::InertiaReading::Bars,
                0.02,
            )
        } else {
            table_7_2(0.02)
        };
        for l in &mut links {
            l.inertia *= s;
        }
        let mut w = FiveLink::from_links(links, 0.02, Terrain::flat()).unwrap();
        if std::env::var("ACT").is_ok() {
            w = w.with_actuators(Some(FiveLinkActuators::THESIS));
        }
        let mut u = five_link_controls();
        if let Ok(v) = std::env::var("U") {
            u = v.split(',').map(|x| x.parse().unwrap()).collect();
        }
        if let Ok(v) = std::env::var("KNEE") {
            let k: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
            w.gains.knee_kp = k[0];
            w.gains.knee_kd = k[1];
            if k.len() > 2 {
                w.gains.knee_bend = k[2];
            }
            if k.len() > 3 {
                w.gains.swing_time = k[3];
            }
        }
        let x0 = five_link_guess(&w);
        let gait = settle(&w, &x0, &u, 40, &settings)
            .and_then(|x| find_gait(&w, &x, &u, &GaitSpec::passive(), &settings));
        let gait = match gait {
            Ok(g) => g,
            Err(e) => {
                println!("scale {s}: no gait: {e}");
                continue;
            }
        };
        let mut peak = [0.0f64; 5];
        let mut rate = [0.0f64; 5];
        let mut over = [0usize; 5];
        let mut n = 0usize;
        let mut f = [0.0; 5];
        let mut tau = [0.0; 5];
        trajectory(&w, &gait.x, &gait.u, &settings.tol, &mut |t, q, _| {
            w.control_force(t, &q.phi[..5], &q.dphi[..5], &gait.u, &mut f);
            Chain::joint_torques_of(&f, &mut tau);
            n += 1;
            for i in 1..5 {
                peak[i] = peak[i].max(tau[i].abs());
                if std::env::var("TRACE").is_ok() && n % 20 == 0 && i == 4 {
                    eprintln!("t {t:.3} tau {:?}", &tau[1..]);
                }
                rate[i] = rate[i].max((q.dphi[i] - q.dphi[i - 1]).abs());
                over[i] += (tau[i].abs() > 6.86) as usize;
            }
        })
        .unwrap();
        println!(
            "scale {s}: period {:.3} s step {:.3} m speed {:.3} m/s rho {:.3} | peak tau knee_st {:.1} hip_st {:.1} hip_sw {:.1} knee_sw {:.1} | rate {:.1} {:.1} {:.1} {:.1} | over7 {:?}/{n}",
            gait.period_s, gait.step_length_m, gait.speed_mps, gait.spectral_radius(),
            peak[1], peak[2], peak[3], peak[4], rate[1], rate[2], rate[3], rate[4], &over[1..]
        );
    }
}
