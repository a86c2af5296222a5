//! The course generator: same seed same course, every course within its model's declared
//! envelope, every course parses back to itself.

use footfall_model::course::{generate, Envelope, ObstacleKind};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{ModelKind, Terrain};

const MODELS: [ModelKind; 2] = [ModelKind::Cgw, ModelKind::FiveLink];

#[test]
fn the_same_seed_gives_the_same_course_and_another_seed_another() {
    for model in MODELS {
        let a = generate(model, 42).unwrap();
        let b = generate(model, 42).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.toml, b.toml);
        assert_ne!(generate(model, 43).unwrap().terrain, a.terrain);
    }
    // the two models' streams are unrelated
    assert_ne!(
        generate(ModelKind::Cgw, 5).unwrap().obstacles[0].x0_m,
        generate(ModelKind::FiveLink, 5).unwrap().obstacles[0].x0_m
    );
}

#[test]
fn every_course_is_within_its_envelope_and_parses_back_to_itself() {
    for model in MODELS {
        let env = Envelope::for_model(model).unwrap();
        let mut seen = std::collections::BTreeSet::new();
        for seed in 0..300 {
            let c = generate(model, seed).unwrap();
            let problems = c.check();
            assert!(problems.is_empty(), "{model:?} seed {seed}: {problems:#?}");
            let parsed = Terrain::from_toml_str(&c.toml)
                .unwrap_or_else(|e| panic!("{model:?} seed {seed}: {e}\n{}", c.toml));
            assert_eq!(parsed, c.terrain, "{model:?} seed {seed}");
            assert!(c.steps as f64 * env.step_length_m > 1.4 * c.end_x_m);
            seen.extend(c.obstacles.iter().map(|o| o.kind));
        }
        // every kind of the envelope is drawn
        let want: std::collections::BTreeSet<_> = env.kinds.iter().map(|r| r.kind).collect();
        assert_eq!(seen, want, "{model:?}");
    }
}

#[test]
fn the_envelopes_are_the_issues() {
    let cgw = Envelope::for_model(ModelKind::Cgw).unwrap();
    assert_eq!(cgw.range(ObstacleKind::Gap).unwrap().size[1], 0.10);
    assert_eq!(cgw.range(ObstacleKind::StepDown).unwrap().size[1], 0.04);
    let ramp = cgw.range(ObstacleKind::Ramp).unwrap().size[1];
    assert!((ramp.to_degrees() - 4.0).abs() < 1e-12);
    assert!(cgw.range(ObstacleKind::CostBump).is_some());
    assert!(cgw.obstacles[0] >= 3, "several obstacles");
    let five = Envelope::for_model(ModelKind::FiveLink).unwrap();
    let bx = five.range(ObstacleKind::Box).unwrap();
    assert_eq!((bx.size, bx.length), ([0.02, 0.05], [0.2, 0.6]));
    assert_eq!(five.range(ObstacleKind::StepUp).unwrap().size[1], 0.03);
    assert_eq!(five.range(ObstacleKind::StepDown).unwrap().size[1], 0.05);
    assert_eq!(five.range(ObstacleKind::Gap).unwrap().size[1], 0.15);
    assert!(five.obstacles[0] >= 2);
    assert!(Envelope::for_model(ModelKind::Nip).is_none());
    assert!(generate(ModelKind::Nip, 1).is_err());
}

#[test]
fn the_envelopes_step_length_is_the_starting_gaits() {
    for model in MODELS {
        let env = Envelope::for_model(model).unwrap();
        let (_, gait) = starting_gait(model, 0.0, &Settings::default()).unwrap();
        assert!(
            (gait.step_length_m - env.step_length_m).abs() < 1e-3,
            "{model:?}: gait {} vs envelope {}",
            gait.step_length_m,
            env.step_length_m
        );
    }
}
