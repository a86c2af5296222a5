//! The curve of capture as an energy per touchdown (thesis 5.1 (5.7), 6.1): on the NIP's curve
//! of capture it is the touchdown's own energy, its sign against the touchdown's energy is the
//! seeder's capture margin's, and a replan carries it, with how each touchdown was placed, as the
//! energy-method seeder computed it (issue 16: the report's energy panel draws it).

use footfall_model::gait::starting_gait;
use footfall_model::models::InvertedPendulum;
use footfall_model::poincare::Settings;
use footfall_model::{FullState, ModelKind, Terrain, Walker};
use footfall_planner::energy::{curve_of_capture, pre_impact_state};
use footfall_planner::mpc::{Mpc, MpcSettings, Placement};
use footfall_planner::seed::{capture_energy, capture_margin, seed_horizon, SeedSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};

const SLOPE: f64 = 0.05235987755982989;

fn energy_of<W: Walker>(w: &W, x: &[f64]) -> f64 {
    let mut q = FullState::<f64>::zeros(w.chain().dof());
    w.unproject(x, &mut q).unwrap();
    w.energy(&q)
}

#[test]
fn on_the_nips_curve_of_capture_the_least_energy_is_the_touchdowns_own() {
    let w = InvertedPendulum::thesis(Terrain::sloped(SLOPE)).unwrap();
    // the section state touching down dx ahead at pre-impact local energy e
    let section = |e: f64, dx: f64| {
        let q: FullState<f64> = pre_impact_state(&w, e, dx, -dx * SLOPE.tan()).unwrap();
        vec![0.0, dx, q.dphi[0]]
    };
    for e in [10.5, 12.0, 14.0] {
        // energy.rs's curve (root finding on E⁺ = mgl), independent of the seeder's model
        let mut dx = 0.8;
        for _ in 0..50 {
            dx = curve_of_capture(&w, e, -dx * SLOPE.tan()).unwrap();
        }
        let x = section(e, dx);
        let u = [dx];
        let own = energy_of(&w, &x);
        let cc = capture_energy(&w, &x, &u).unwrap();
        assert!(
            (cc - own).abs() < 1e-6 * own.abs(),
            "E = {e}: on the curve, {cc} J against the touchdown's {own} J"
        );
        // a shorter step at the same energy is left of the curve, a longer one right of it
        for (f, left) in [(0.8, true), (1.1, false)] {
            let x = section(e, f * dx);
            let (own, cc) = (
                energy_of(&w, &x),
                capture_energy(&w, &x, &[f * dx]).unwrap(),
            );
            let margin = capture_margin(&w, &x, &[f * dx]).unwrap();
            assert_eq!(own > cc, left, "E = {e}, step {f} dx: {own} J vs {cc} J");
            assert_eq!(
                margin > 0.0,
                left,
                "E = {e}, step {f} dx: margin {margin} J"
            );
        }
    }
}

#[test]
fn the_seeds_curve_of_capture_lies_where_its_capture_margin_changes_sign() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (w, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
        let w = w.with_planning_margins(true).on(Terrain::flat());
        let s = SeedSettings::for_gait(&w, &gait);
        let seed = seed_horizon(&w, &gait.x, &[], 5, &s).unwrap();
        assert_eq!(seed.capture_energy_j.len(), 5);
        for k in 0..5 {
            let (m, cc) = (seed.capture_margin_j[k], seed.capture_energy_j[k]);
            let own = energy_of(&w, &seed.x[k + 1]);
            assert!(m.is_finite() && cc.is_finite(), "{kind:?} step {k}");
            assert_eq!(
                m > 0.0,
                own > cc,
                "{kind:?} step {k}: margin {m} J, {own} vs {cc} J"
            );
        }
    }
}

/// A CGW on flat ground: the planner's first replan and the one after it.
#[test]
fn a_replan_carries_the_curve_of_capture_the_seeder_computed_for_the_steps_it_placed() {
    let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let terrain = Terrain::flat();
    let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
    let n = MpcSettings::default().steps;
    // no SLQ iteration: the plan is the seed's rollout, so its touchdowns are the seeder's
    let settings = MpcSettings {
        max_iterations: 0,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(walker.clone(), gait.clone(), settings);
    let r = mpc
        .replan(0, &gait.x, &gait.u, terrain.clone(), &cloud, None)
        .unwrap();
    assert_eq!(r.plan.u.len(), n, "{:?}", r.warnings);
    // the seeder, run as the replan runs it: from the predicted touchdown x*_0, no prefix
    let planning = walker.with_planning_margins(true).on(terrain.clone());
    let x1 = r.plan.x[0].as_slice().to_vec();
    let seed = seed_horizon(
        &planning,
        &x1,
        &[],
        n,
        &SeedSettings::for_gait(&planning, &gait),
    )
    .unwrap();
    // touchdown 0 is under way (no plan placed it); touchdown i + 1 is where seed step i lands
    let mut placed = vec![Placement::Unknown];
    placed.extend(seed.phase.iter().map(|p| Placement::EnergyMethod(*p)));
    assert_eq!(r.placement, placed);
    assert_eq!(r.capture_energy_j.len(), n);
    for i in 1..n {
        let d = (r.plan.x[i].as_slice().iter())
            .zip(&seed.x[i])
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(d < 1e-9, "touchdown {i}: plan and seed differ by {d}");
        let (carried, seeded) = (r.capture_energy_j[i], seed.capture_energy_j[i - 1]);
        assert!(
            (carried - seeded).abs() < 1e-9,
            "touchdown {i}: carried {carried} J, the seeder's {seeded} J"
        );
        // below the touchdown's energy: the seeder kept every new step left of the curve
        assert!(carried < energy_of(&planning, &seed.x[i]), "touchdown {i}");
    }

    // the next replan keeps the first's steps as its prefix, and their placement with them;
    // SLQ iterates now, and the curve of capture is the one at its own touchdowns
    let mut mpc = Mpc::new(walker.clone(), gait.clone(), MpcSettings::default());
    let first = mpc
        .replan(0, &gait.x, &gait.u, terrain.clone(), &cloud, None)
        .unwrap();
    let (x, u) = (
        first.plan.x[0].as_slice().to_vec(),
        first.plan.u[0].as_slice().to_vec(),
    );
    let next = mpc.replan(1, &x, &u, terrain, &cloud, None).unwrap();
    assert_eq!(next.stitched_steps, n - 1);
    assert_eq!(next.placement[..n], first.placement[1..]);
    assert!(
        matches!(next.placement[n], Placement::EnergyMethod(_)),
        "{:?}",
        next.placement
    );
    let physical = walker.with_planning_margins(false).on(Terrain::flat());
    for i in 0..n {
        let want = capture_energy(
            &physical,
            next.plan.x[i].as_slice(),
            next.plan.u[i].as_slice(),
        )
        .unwrap();
        assert_eq!(
            next.capture_energy_j[i].to_bits(),
            want.to_bits(),
            "step {i}"
        );
    }
}
