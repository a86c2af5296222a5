//! Time of one evaluation of P for the CGW (thesis Table 7.1): a plain rollout, analytic A, B,
//! and forward / central differences, at the passive 3° gait with every control active.
//! `footfall bench jacobians` measures the same point, with the same finite-difference steps
//! (each the best of [`jacobian_accuracy`]'s sweep against the same reference), and adds the
//! errors.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use footfall_model::gait::starting_gait;
use footfall_model::jacobian_accuracy::{jacobian_accuracy, CGW_BENCH_CONTROLS};
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::ModelKind;

fn jacobians(c: &mut Criterion) {
    let settings = Settings::default();
    let (w, gait) = starting_gait(ModelKind::Cgw, 3f64.to_radians(), &settings)
        .expect("the CGW's passive 3° gait");
    let (x, u) = (gait.x, CGW_BENCH_CONTROLS.to_vec());
    let mut d = StepData::new(&w);
    let acc = jacobian_accuracy(&w, &mut d, &x, &u, &settings, &mut |_| {})
        .expect("the reference steps")
        .expect("a finite-difference step that works");
    let with_step = |fd_step| Settings {
        fd_step,
        ..settings
    };
    let cases = [
        ("cgw_rollout", None, settings),
        ("cgw_analytic", Some(JacobianMethod::Analytic), settings),
        (
            "cgw_forward",
            Some(JacobianMethod::Forward),
            with_step(acc.forward.best_step),
        ),
        (
            "cgw_central",
            Some(JacobianMethod::Central),
            with_step(acc.central.best_step),
        ),
    ];
    for (name, method, s) in cases {
        c.bench_function(name, |b| {
            b.iter(|| {
                step(
                    &w,
                    black_box(&mut d),
                    black_box(&x),
                    black_box(&u),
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
