//! A nominal gait as a function of time since impact, for controllers that act "about the
//! nominal gait" (Fig 7.1: the CGW's hip PD on θ̄ = θ - θ_ref(t)).
//!
//! Stored as the integrator's accepted points (t, θ, θ̇, θ̈) and read back by cubic Hermite
//! interpolation, which is C¹ in both θ and θ̇. Beyond its end (a step that lasts longer than
//! the nominal one) the reference continues at its final velocity, so θ_ref and θ̇_ref stay
//! continuous.

/// A sampled joint-space trajectory of `n` joints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Reference {
    n: usize,
    t: Vec<f64>,
    /// Per sample: θ (n), θ̇ (n), θ̈ (n).
    y: Vec<f64>,
}

impl Reference {
    /// From samples at strictly increasing times; each sample is [θ, θ̇, θ̈] (3n values).
    pub fn new(n: usize, t: Vec<f64>, y: Vec<f64>) -> Option<Reference> {
        if t.len() < 2 || y.len() != t.len() * 3 * n || t.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        Some(Reference { n, t, y })
    }

    pub fn joints(&self) -> usize {
        self.n
    }

    /// Duration covered, s.
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// θ_ref(t) and θ̇_ref(t) into `pos` and `vel`.
    pub fn eval(&self, t: f64, pos: &mut [f64], vel: &mut [f64]) {
        let n = self.n;
        let last = self.t.len() - 1;
        if t >= self.t[last] {
            let y = &self.y[last * 3 * n..(last + 1) * 3 * n];
            let dt = t - self.t[last];
            for j in 0..n {
                pos[j] = y[j] + y[n + j] * dt;
                vel[j] = y[n + j];
            }
            return;
        }
        let i = match self.t.partition_point(|&ti| ti <= t) {
            0 => 0,
            k => k - 1,
        };
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let s = ((t - t0) / h).clamp(0.0, 1.0);
        let (h00, h10, h01, h11) = hermite(s);
        let a = &self.y[i * 3 * n..(i + 1) * 3 * n];
        let b = &self.y[(i + 1) * 3 * n..(i + 2) * 3 * n];
        for j in 0..n {
            let (p0, v0, a0) = (a[j], a[n + j], a[2 * n + j]);
            let (p1, v1, a1) = (b[j], b[n + j], b[2 * n + j]);
            pos[j] = h00 * p0 + h10 * h * v0 + h01 * p1 + h11 * h * v1;
            vel[j] = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1;
        }
    }
}

fn hermite(s: f64) -> (f64, f64, f64, f64) {
    let s2 = s * s;
    let s3 = s2 * s;
    (
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        -2.0 * s3 + 3.0 * s2,
        s3 - s2,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_cubic_and_extrapolates_at_the_end() {
        // θ = t³, θ̇ = 3t², θ̈ = 6t sampled at 0, 0.5, 1
        let ts = vec![0.0, 0.5, 1.0];
        let y: Vec<f64> = ts
            .iter()
            .flat_map(|&t: &f64| [t.powi(3), 3.0 * t * t, 6.0 * t])
            .collect();
        let r = Reference::new(1, ts, y).unwrap();
        let (mut p, mut v) = ([0.0], [0.0]);
        r.eval(0.3, &mut p, &mut v);
        assert!((p[0] - 0.027).abs() < 1e-12, "{}", p[0]);
        r.eval(2.0, &mut p, &mut v);
        assert_eq!((p[0], v[0]), (4.0, 3.0));
    }
}
