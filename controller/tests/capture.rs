//! The capture step, verified on the model's Poincaré map: from the gait's touchdown the stance
//! leg must not vault over (no forward touchdown, the walker rotates back), while the nominal
//! controls from the same state do complete the step.

mod common;

use footfall_controller::capture::{capture_controls, cgw_critical_rate};
use footfall_controller::CaptureConfig;
use footfall_model::integrate::Tolerances;
use footfall_model::models::{FullState, Walker};
use footfall_model::poincare::{step, trajectory, Settings, StepData};
use footfall_model::{ModelError, ModelKind};

#[test]
fn cgw_capture_step_falls_back_instead_of_vaulting() {
    let (w, g) = common::gait(ModelKind::Cgw);
    let s = Settings::default();
    let mut d = StepData::new(&w);
    // the nominal controls complete the step
    step(&w, &mut d, &g.x, &g.u, None, &s).expect("nominal step");
    let cfg = CaptureConfig::default();
    // from the gait and from a faster touchdown (more energy to shed)
    for scale in [1.0, 1.1] {
        let mut x = g.x.clone();
        x[2] *= scale;
        x[3] *= scale;
        let mut q = FullState::zeros(2);
        w.unproject(&x, &mut q).unwrap();
        let u = capture_controls(&w, &q, &g.u, &cfg);
        eprintln!("scale {scale}: u_I1 = {}", u[0]);
        assert!(u[0] > 0.0 && u[0] < cfg.cgw_max_impulse, "u_I1 = {}", u[0]);
        assert_eq!(&u[1..], &[0.0; 5], "no rear-toe impulse, passive swing");
        // the new stance leg keeps too little forward rate to pass the vertical
        let mut qp = FullState::zeros(2);
        w.impact(&q, &u, &mut qp);
        let target = -cfg.cgw_rate_fraction * cgw_critical_rate(&w, qp.phi[0]);
        assert!(
            (qp.dphi[0] - target).abs() < 1e-9,
            "{} vs {target}",
            qp.dphi[0]
        );
        assert!(
            qp.phi[0] > 0.0,
            "the new stance leg leans back after impact"
        );
        // P has no next touchdown
        match step(&w, &mut d, &x, &u, None, &s) {
            Err(ModelError::Fell(f)) => eprintln!("capture from scale {scale}: {f}"),
            other => panic!("the capture step must not complete a step: {other:?}"),
        }
        // and the hip never passes over the stance foot
        let mut min_phi0 = f64::INFINITY;
        let tol = Tolerances {
            t_max: 2.0,
            ..s.tol
        };
        let _ = trajectory(&w, &x, &u, &tol, &mut |_, q, _| {
            min_phi0 = min_phi0.min(q.phi[0]);
        });
        assert!(
            min_phi0 > 0.0,
            "the stance leg vaulted over: min φ0 = {min_phi0}"
        );
    }
}
