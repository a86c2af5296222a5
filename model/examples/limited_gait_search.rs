//! Experiment: nominal 5-link controls and knee-loop gains under the thesis robot's actuators
//! (bars inertias) that keep the gait off the actuators' limits. Prints, per candidate that has
//! a stable gait, the largest fraction of the step's time a joint spends within 2 % of its
//! envelope, best first.
use footfall_model::actuator::{
    ActuatorChoice, FiveLinkActuators, FiveLinkSpec, InertiaReading, AT_LIMIT_FRACTION,
};
use footfall_model::gait::{find_gait, five_link_guess, settle, GaitSpec};
use footfall_model::models::five_link::FiveLink;
use footfall_model::poincare::{trajectory, Settings};
use footfall_model::{Chain, Terrain, Walker};

fn main() {
    let settings = Settings::default();
    let spec = FiveLinkSpec {
        actuators: ActuatorChoice::Thesis,
        inertia: InertiaReading::Bars,
    };
    let act = FiveLinkActuators::THESIS;
    let mut rows = Vec::new();
    let knees: Vec<(f64, f64, f64, f64)> = match std::env::var("BENDS") {
        Ok(_) => [(15.0, 1.0), (20.0, 1.5), (30.0, 2.0)]
            .iter()
            .flat_map(|&(k, d)| {
                [
                    (0.9, 0.45),
                    (0.9, 0.55),
                    (1.1, 0.55),
                    (1.1, 0.65),
                    (1.3, 0.65),
                    (0.7, 0.65),
                    (1.2, 0.5),
                ]
                .map(move |(b, t)| (k, d, b, t))
            })
            .collect(),
        Err(_) => vec![
            (20.0, 1.5, 0.9, 0.45),
            (30.0, 2.0, 0.9, 0.45),
            (15.0, 1.0, 0.9, 0.45),
        ],
    };
    let us: Vec<[f64; 6]> = match std::env::var("BENDS") {
        Ok(_) => vec![
            [30.0, 15.0, 3.0, 2.0, 0.36, 0.98],
            [40.0, 15.0, 3.0, 2.0, 0.36, 0.98],
            [30.0, 15.0, 3.0, 2.0, 0.36, 0.99],
        ],
        Err(_) => {
            let mut v = Vec::new();
            for kp3 in [20.0, 30.0, 40.0] {
                for kd3 in [3.0, 6.0] {
                    for kp4 in [15.0, 30.0] {
                        for kd4 in [1.0, 2.0] {
                            for ls in [0.28, 0.32, 0.36] {
                                for lw in [0.98, 0.99] {
                                    v.push([kp3, kp4, kd3, kd4, ls, lw]);
                                }
                            }
                        }
                    }
                }
            }
            v
        }
    };
    for &(kk, kd, bend, swing_time) in &knees {
        for u6 in &us {
            {
                {
                    {
                        {
                            {
                                let mut w = FiveLink::of_spec(&spec, Terrain::flat()).unwrap();
                                w.gains.knee_kp = kk;
                                w.gains.knee_kd = kd;
                                w.gains.knee_bend = bend;
                                w.gains.swing_time = swing_time;
                                let u = u6.to_vec();
                                let Ok(g) = settle(&w, &five_link_guess(&w), &u, 40, &settings)
                                    .and_then(|x| {
                                        find_gait(&w, &x, &u, &GaitSpec::passive(), &settings)
                                    })
                                else {
                                    continue;
                                };
                                if !g.is_stable() {
                                    continue;
                                }
                                let mut at = [0.0f64; 5];
                                let (mut last_t, mut f, mut tau) = (0.0, [0.0; 5], [0.0; 5]);
                                let mut peak = [0.0f64; 5];
                                let mut near = 0.0f64;
                                let mut low = f64::INFINITY;
                                trajectory(&w, &g.x, &g.u, &settings.tol, &mut |t, q, _| {
                                    let dt = t - last_t;
                                    let foot = w.chain().end_effector(q.base, &q.phi[..5]);
                                    let ahead = foot[0] - q.base[0];
                                    // over the gap between the feet: from 5 cm behind the
                                    // stance foot to 5 cm short of the touchdown
                                    if ahead > -0.25 && ahead < g.x[1] - 0.05 && t > 0.05 {
                                        low = low.min(foot[1] - q.base[1]);
                                    }
                                    last_t = t;
                                    w.control_force(t, &q.phi[..5], &q.dphi[..5], &g.u, &mut f);
                                    Chain::joint_torques_of(&f, &mut tau);
                                    for j in 1..5 {
                                        let l = act.of_joint(j).unwrap().limits();
                                        let rate = q.dphi[j] - q.dphi[j - 1];
                                        if l.at_limit(tau[j], rate, AT_LIMIT_FRACTION) {
                                            at[j] += dt;
                                        }
                                        peak[j] = peak[j].max(tau[j].abs());
                                        if tau[j].abs()
                                            >= (1.0 - AT_LIMIT_FRACTION) * l.peak_torque_nm
                                        {
                                            near += dt / 4.0;
                                        }
                                    }
                                })
                                .unwrap();
                                let worst =
                                    at[1..].iter().fold(0.0f64, |a, &b| a.max(b)) / g.period_s;
                                let near = near / g.period_s;
                                rows.push((near + 0.2 * worst, format!(
                                    "knee {kk},{kd} bend {bend} over {swing_time} s u {u:?}: clearance {low:.3} period {:.3} speed {:.3} rho {:.2} near-peak {near:.3} envelope {:.3} [{:.2} {:.2} {:.2} {:.2}] peak {:.1} {:.1} {:.1} {:.1}",
                                    g.period_s, g.speed_mps, g.spectral_radius(), worst,
                                    at[1] / g.period_s, at[2] / g.period_s, at[3] / g.period_s, at[4] / g.period_s,
                                    peak[1], peak[2], peak[3], peak[4]
                                )));
                            }
                        }
                    }
                }
            }
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, r) in rows.iter().take(25) {
        println!("{r}");
    }
    println!("{} stable candidates", rows.len());
}
