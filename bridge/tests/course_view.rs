//! Generated courses put every obstacle beyond what the range camera sees from where the sim
//! starts the walk (`footfall_model::course::Envelope::first_obstacle_x_m`).

use footfall_bridge::sim_node::SimConfig;
use footfall_model::camera::{cast, ray_direction, Camera};
use footfall_model::course::{generate, Envelope};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_sim::{camera_pose, World};
use rand::SeedableRng;

#[test]
fn the_first_scan_of_a_generated_course_sees_no_obstacle() {
    let cfg = SimConfig::default();
    let cam = Camera {
        noise_std_m: 0.0,
        ..cfg.camera
    };
    for model in [ModelKind::Cgw, ModelKind::FiveLink] {
        let env = Envelope::for_model(model).unwrap();
        for seed in 0..20 {
            let course = generate(model, seed).unwrap();
            // the sim's start state (footfall_bridge::sim_node::run)
            let (walker, gait) =
                starting_gait(model, course.terrain.slope, &Settings::default()).unwrap();
            let mut x0 = gait.x.clone();
            x0[0] = cfg.start_x;
            let world = World::new(walker.on(course.terrain.clone()), &x0, &gait.u).unwrap();
            let pose = camera_pose(&world);
            assert!(
                pose.x + cam.range_max_m < env.first_obstacle_x_m,
                "{model:?}: camera at x = {} sees to {}",
                pose.x,
                pose.x + cam.range_max_m
            );
            let first = course
                .obstacles
                .iter()
                .map(|o| o.x0_m)
                .fold(f64::INFINITY, f64::min);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let scan = cast(&course.terrain, &pose, &cam, &mut rng);
            for (a, r) in scan.angles.iter().zip(&scan.ranges) {
                if r.is_finite() {
                    let x = pose.x + r * ray_direction(&pose, &cam, *a).0;
                    assert!(x < first, "{model:?} seed {seed}: a ray hits x = {x}");
                }
            }
        }
    }
}
