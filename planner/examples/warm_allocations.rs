//! How many heap allocations a warm SLQ replan makes (issue 12 asks for none per iteration once
//! warm): a counting global allocator around `solve_warm` one step after `footfall bench plan`'s
//! cold 10-step plan (the CGW over the cost band, the 5-link over the box from x = 0.1 m), with
//! the stack's `warm_tol` and with 0 (iterating as a cold solve does).
//!
//! ```sh
//! cargo run --release -p footfall-planner --example warm_allocations
//! ```

use footfall_model::alloc_count::{thread_allocations, Counting};
use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::mpc::default_warm_tol;
use footfall_planner::plan_report::PlanSetup;
use footfall_planner::{solve, solve_warm, SlqOptions};

#[global_allocator]
static GLOBAL: Counting = Counting;

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const BOX: &str = include_str!("../../deploy/terrains/box.toml");

fn main() {
    for (kind, file, start_x) in [(ModelKind::Cgw, BAND, 0.0), (ModelKind::FiveLink, BOX, 0.1)] {
        let terrain = Terrain::from_toml_str(file).expect("a built-in terrain");
        let mut s = PlanSetup::new(kind, terrain, 10, start_x, JacobianMethod::Analytic)
            .expect("the bench's plan");
        let p = &mut s.problem;
        let plan = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).expect("a cold plan");
        let mut shifted = p.cost.clone();
        shifted.shift(None);
        for tol in [default_warm_tol(kind), 0.0] {
            let o = SlqOptions {
                warm_tol: tol,
                ..p.options.clone()
            };
            // once warm: the first call sizes whatever is sized once
            solve_warm(&mut p.model, &shifted, &plan, &o, &[]).expect("a warm plan");
            let before = thread_allocations();
            let warm = solve_warm(&mut p.model, &shifted, &plan, &o, &[]).expect("a warm plan");
            let n = thread_allocations() - before;
            let linearized: usize = warm.log.iter().map(|l| l.linearizations).sum();
            println!(
                "{}, warm_tol {tol}: {} iterations, {linearized} linearized steps, {n} allocations",
                kind.name(),
                warm.iterations()
            );
        }
    }
}
