//! The simulated robot's joints deliver what their actuators can: a commanded torque beyond a
//! module's speed-torque envelope acts at the envelope in the truth.

use footfall_model::actuator::{ActuatorChoice, FiveLinkActuators, FiveLinkSpec, InertiaReading};
use footfall_model::gait::starting_gait_of;
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, Chain, ModelKind};
use footfall_sim::World;

fn worlds() -> (World, World) {
    let spec = |actuators| FiveLinkSpec {
        actuators,
        inertia: InertiaReading::Bars,
    };
    let s = Settings::default();
    let (limited, gait) =
        starting_gait_of(ModelKind::FiveLink, 0.0, &s, &spec(ActuatorChoice::Thesis)).unwrap();
    let (ideal, _) =
        starting_gait_of(ModelKind::FiveLink, 0.0, &s, &spec(ActuatorChoice::Ideal)).unwrap();
    assert!(matches!(&limited, AnyWalker::FiveLink(w) if w.actuators.is_some()));
    // a world starts in the swing after the section state's impact
    let a = World::new(limited, &gait.x, &gait.u).unwrap();
    let b = World::new(ideal, &gait.x, &gait.u).unwrap();
    (a, b)
}

#[test]
fn a_torque_above_the_envelope_is_delivered_at_the_envelope() {
    let (mut limited, mut ideal) = worlds();
    // 20 N·m at the stance knee, -15 at the swing hip: both beyond the modules' 7 N·m
    let tau = [0.0, 20.0, 1.0, -15.0, 0.5];
    let mut force = [0.0; 5];
    Chain::add_joint_torques(&tau, &mut force);
    let q = limited.state();
    let rate: Vec<f64> = (0..5)
        .map(|j| {
            if j == 0 {
                0.0
            } else {
                q.dphi[j] - q.dphi[j - 1]
            }
        })
        .collect();
    let act = FiveLinkActuators::THESIS;
    let mut clamped = tau;
    assert_eq!(act.clamp_joint_torques(&mut clamped, &rate), 2);
    assert!(clamped[1] <= 7.0 && clamped[3] >= -7.0);
    assert_eq!((clamped[2], clamped[4]), (1.0, 0.5));
    let mut delivered = force;
    limited.deliver(&mut delivered);
    let mut expected = [0.0; 5];
    Chain::add_joint_torques(&clamped, &mut expected);
    for (d, e) in delivered.iter().zip(&expected) {
        assert!((d - e).abs() < 1e-12, "{delivered:?} vs {expected:?}");
    }
    // the physics under the command is the ideal robot's under the clamped torques
    limited.advance(1e-3, &force);
    ideal.advance(1e-3, &expected);
    let (a, b) = (limited.state(), ideal.state());
    for i in 0..5 {
        assert!((a.phi[i] - b.phi[i]).abs() < 1e-12 && (a.dphi[i] - b.dphi[i]).abs() < 1e-9);
    }
    // and differs from the ideal robot's under the command itself
    let (_, mut unlimited) = worlds();
    unlimited.advance(1e-3, &force);
    let c = unlimited.state();
    assert!((0..5).any(|i| (c.dphi[i] - a.dphi[i]).abs() > 1e-3));
}
