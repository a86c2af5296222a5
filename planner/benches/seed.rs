//! Time of the energy-method seeder (thesis 6.2): a fresh 6-step 5-link seed over the box of
//! deploy/terrains/box.toml, and a search that fails (a CGW before a gap it cannot cross,
//! bounded at 300 evaluations of P), each with its candidates evaluated on one thread and on
//! two (`SeedSettings::threads`).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::seed::{seed_horizon, SeedSettings};

const BOX: &str = include_str!("../../deploy/terrains/box.toml");
const WALL_OF_GAP: &str = "profile = [[-2.0, 0.0], [12.0, 0.0]]\ngaps = [[1.0, 2.2]]\n";

fn seeds(c: &mut Criterion) {
    for (name, kind, text, budget) in [
        ("five_link_box", ModelKind::FiveLink, BOX, 2000),
        ("cgw_failing_search", ModelKind::Cgw, WALL_OF_GAP, 300),
    ] {
        let terrain = Terrain::from_toml_str(text).expect("the terrain");
        let (w, gait) = starting_gait(kind, terrain.slope, &Settings::default()).expect("a gait");
        let w = w.on(terrain);
        for threads in [1, 2] {
            let s = SeedSettings {
                threads,
                max_rollouts: budget,
                ..SeedSettings::for_gait(&w, &gait)
            };
            c.bench_function(&format!("seed_{name}_threads_{threads}"), |b| {
                b.iter(|| seed_horizon(&w, black_box(&gait.x), &[], 6, &s))
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(5));
    targets = seeds
}
criterion_main!(benches);
