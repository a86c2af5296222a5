//! Time of a 10-step SLQ plan of the CGW over the cost band of Fig 7.2 / 7.3
//! (deploy/terrains/cgw-cost-band.toml): a cold solve from the gait's controls, and a warm
//! replan one step later (horizon shifted by one step, seeded with the shifted plan, reusing its
//! linearization: `solve_warm`).
//! The cold solve also with forward-difference Jacobians, for the ratio. `footfall bench plan`
//! measures the same and adds the 5-link.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{ModelKind, Terrain};
use footfall_planner::foothold_problem::{foothold_problem, FootholdProblem, FootholdSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{solve, solve_warm, SlqSolution};

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const STEPS: usize = 10;

fn problem(method: JacobianMethod) -> FootholdProblem {
    let terrain = Terrain::from_toml_str(BAND).expect("the cost-band terrain");
    let (w, gait) = starting_gait(ModelKind::Cgw, terrain.slope, &Settings::default())
        .expect("the CGW's passive 3° gait");
    let start_x = 0.0;
    let cloud = CostCloud::from_terrain_in(
        &terrain,
        start_x - 1.0,
        start_x + (STEPS + 2) as f64 + 2.0,
        &DeriveParams::default(),
    );
    let s = FootholdSettings::for_model(ModelKind::Cgw, STEPS, start_x);
    foothold_problem(w.on(terrain), &gait, &cloud, &s, method).expect("the walk problem")
}

fn cold(p: &mut FootholdProblem) -> SlqSolution {
    solve(
        &mut p.model,
        black_box(&p.cost),
        black_box(&p.x0),
        black_box(&p.seed),
        &p.options,
    )
    .expect("a cold plan")
}

fn plans(c: &mut Criterion) {
    let mut p = problem(JacobianMethod::Analytic);
    c.bench_function("cgw_plan_cold", |b| b.iter(|| cold(&mut p)));
    let mut fd = problem(JacobianMethod::Forward);
    c.bench_function("cgw_plan_cold_forward_differences", |b| {
        b.iter(|| cold(&mut fd))
    });

    // one step later: drop the first step, seed with the rest of the plan
    let plan = cold(&mut p);
    let mut shifted = p.cost.clone();
    shifted.shift(None);
    c.bench_function("cgw_plan_warm", |b| {
        b.iter(|| {
            solve_warm(
                &mut p.model,
                black_box(&shifted),
                black_box(&plan),
                &p.options,
                &[],
            )
            .expect("a warm plan")
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(10));
    targets = plans
}
criterion_main!(benches);
