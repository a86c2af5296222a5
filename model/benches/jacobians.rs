//! Time of one evaluation of P for the CGW (thesis Table 7.1): a plain rollout, analytic A, B,
//! and forward / central differences, at the passive 3° gait with every control active.
//! `footfall bench jacobians` measures the same point and adds the errors.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{max_rel_error, step, JacobianMethod, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind};
use nalgebra::DMatrix;

/// Both toe impulses and all hip gains on, so that every column of B is nontrivial.
const CONTROLS: [f64; 6] = [0.2, 0.3, 2.0, 1.0, 0.5, 0.2];

/// The finite-difference steps tried; the one closest to the reference is timed.
const FD_STEPS: [f64; 11] = [
    1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8,
];

struct Point {
    w: AnyWalker,
    x: Vec<f64>,
    u: Vec<f64>,
}

impl Point {
    fn new() -> Point {
        let (w, gait) = starting_gait(ModelKind::Cgw, 3f64.to_radians(), &Settings::default())
            .expect("the CGW's passive 3° gait");
        Point {
            w,
            x: gait.x,
            u: CONTROLS.to_vec(),
        }
    }

    fn jacobian(&self, d: &mut StepData, m: JacobianMethod, s: &Settings) -> Option<DMatrix<f64>> {
        step(&self.w, d, &self.x, &self.u, Some(m), s).ok()?;
        Some(d.ab())
    }

    /// The step of `m` whose [A | B] is closest to central differences at rtol 1e-13.
    fn best_step(&self, m: JacobianMethod) -> f64 {
        let base = Settings::default();
        let mut d = StepData::new(&self.w);
        let tight = Settings {
            tol: base.tol.with_rtol(1e-13),
            fd_step: 1e-5,
        };
        let reference = self
            .jacobian(&mut d, JacobianMethod::Central, &tight)
            .expect("reference Jacobians");
        FD_STEPS
            .iter()
            .filter_map(|&h| {
                let j = self.jacobian(&mut d, m, &Settings { fd_step: h, ..base })?;
                Some((h, max_rel_error(&j, &reference)))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(base.fd_step, |(h, _)| h)
    }
}

fn jacobians(c: &mut Criterion) {
    let p = Point::new();
    let settings = Settings::default();
    let mut d = StepData::new(&p.w);
    let cases = [
        ("cgw_rollout", None, settings),
        ("cgw_analytic", Some(JacobianMethod::Analytic), settings),
        (
            "cgw_forward",
            Some(JacobianMethod::Forward),
            Settings {
                fd_step: p.best_step(JacobianMethod::Forward),
                ..settings
            },
        ),
        (
            "cgw_central",
            Some(JacobianMethod::Central),
            Settings {
                fd_step: p.best_step(JacobianMethod::Central),
                ..settings
            },
        ),
    ];
    for (name, method, s) in cases {
        c.bench_function(name, |b| {
            b.iter(|| {
                step(
                    &p.w,
                    black_box(&mut d),
                    black_box(&p.x),
                    black_box(&p.u),
                    method,
                    &s,
                )
                .expect("one step of P")
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(5));
    targets = jacobians
}
criterion_main!(benches);
