use footfall_model::gait::*;
use footfall_model::poincare::*;
use footfall_model::*;
fn main() {
    let w = models::FiveLink::thesis(Terrain::flat()).unwrap();
    let s = Settings::default();
    let u = five_link_controls();
    let mut x = five_link_guess(&w);
    let mut d = StepData::new(&w);
    for i in 0..30 {
        match step(&w, &mut d, &x, &u, None, &s) {
            Ok(o) => { println!("{i} t={:.3} x={:.3?}", o.t_c, d.x_next); x = d.x_next.clone(); x[0]=0.0; }
            Err(e) => { println!("{i} err {e}"); break; }
        }
    }
}
