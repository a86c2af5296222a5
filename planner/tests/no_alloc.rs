//! SLQ's iterations allocate nothing once its workspace is made (issue 12): a warm replan that
//! iterates several times allocates exactly as much as the same replan stopped after its first
//! backward pass, so every further iteration (backward pass, line search over α, the accepted
//! trial's linearization, its log line) allocates nothing. Counted by a global allocator, on
//! the test's own thread, for the CGW over the cost band and the 5-link over the box, as
//! `footfall bench plan` plans them.

use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::plan_report::PlanSetup;
use footfall_planner::{solve, solve_warm, SlqOptions, SlqSolution};

use footfall_model::alloc_count::{thread_allocations as allocs, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const BOX: &str = include_str!("../../deploy/terrains/box.toml");

/// The allocations of `solve` stopped at its first backward pass (or the second, where the first
/// raised μ) and iterated on; asserts that the second iterates at least three times more.
fn allocations(
    what: &str,
    mut solve: impl FnMut(&SlqOptions) -> SlqSolution,
    stop_at_once: SlqOptions,
    iterate: SlqOptions,
) -> (usize, usize, SlqSolution) {
    let count = |solve: &mut dyn FnMut(&SlqOptions) -> SlqSolution, o: &SlqOptions| {
        let before = allocs();
        let plan = solve(o);
        (allocs() - before, plan)
    };
    let (short_allocs, short) = count(&mut solve, &stop_at_once);
    let (long_allocs, long) = count(&mut solve, &iterate);
    assert!(short_allocs > 0, "{what}: the counter sees the solve's own");
    // (a first backward pass that has to raise μ does not stop the solve: one iteration)
    assert!(short.iterations() <= 1, "{what}: {:?}", short.status);
    assert!(
        long.iterations() >= short.iterations() + 3,
        "{what}: the iterated solve takes {} iterations ({:?}), the stopped one {}",
        long.iterations(),
        long.status,
        short.iterations()
    );
    (short_allocs, long_allocs, long)
}

#[test]
fn slq_allocates_nothing_per_iteration_cold_or_warm() {
    // the 5-link's 10-step replan over the box converges at once even as a cold solve would
    // (BENCHMARKS.md): its 5-step one iterates
    for (kind, file, start_x, steps) in [
        (ModelKind::Cgw, BAND, 0.0, 10),
        (ModelKind::FiveLink, BOX, 0.1, 5),
    ] {
        let name = kind.name();
        let terrain = Terrain::from_toml_str(file).unwrap();
        let mut s =
            PlanSetup::new(kind, terrain, steps, start_x, JacobianMethod::Analytic).unwrap();
        let p = &mut s.problem;
        let with = |f: &dyn Fn(&mut SlqOptions)| {
            let mut o = p.options.clone();
            f(&mut o);
            o
        };
        // cold: stopped by the tolerances at once (the first step that lowers the cost
        // converges), and as the planner solves it
        let at_once = with(&|o| {
            o.tol_uff = f64::INFINITY;
            o.tol_cost = f64::INFINITY;
        });
        let (short, long, plan) = allocations(
            &format!("{name} cold"),
            |o| solve(&mut p.model, &p.cost, &p.x0, &p.seed, o).unwrap(),
            at_once,
            p.options.clone(),
        );
        assert_eq!(
            long,
            short,
            "{name} cold: {} iterations allocate {} more than at most one",
            plan.iterations(),
            long as i64 - short as i64
        );
        // warm, one step later: stopped by the warm rule at once, and iterated on as a cold
        // solve is (warm_tol 0)
        let mut shifted = p.cost.clone();
        shifted.shift(None);
        let (short, long, warm) = allocations(
            &format!("{name} warm"),
            |o| solve_warm(&mut p.model, &shifted, &plan, o, &[]).unwrap(),
            with(&|o| {
                o.warm_tol = f64::INFINITY;
                o.tol_cost = f64::INFINITY;
            }),
            with(&|o| o.warm_tol = 0.0),
        );
        assert_eq!(
            long,
            short,
            "{name} warm: {} iterations allocate {} more than at most one",
            warm.iterations(),
            long as i64 - short as i64
        );
    }
}
