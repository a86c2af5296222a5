use footfall_model::gait::*;
use footfall_model::poincare::*;
use footfall_model::*;
fn main() {
    let s = Settings::default();
    for (k, sl) in [(ModelKind::Cgw, 3f64.to_radians()), (ModelKind::Cgw, 0.0), (ModelKind::Nip, 3f64.to_radians())] {
        match starting_gait(k, sl, &s) {
            Ok((_, g)) => println!("{k:?} {sl}: x={:.5?} u={:.4?} T={:.4} eig={:?}", g.x, g.u, g.period_s, g.eigenvalues.iter().map(|e| e.norm()).collect::<Vec<_>>()),
            Err(e) => println!("{k:?} {sl}: {e}"),
        }
    }
}
