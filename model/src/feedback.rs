//! The once-per-step feedback law of an SLQ plan (thesis 4.2.1, (4.20)):
//! u_n = u*_n + K_n (x_n - x*_n), clipped to the control bounds, with the correction
//! K_n (x_n - x*_n) kept within a trust region.
//!
//! The gains are those of the plan's linearization, valid near x*_n. Where SLQ returns a step
//! whose map is very sensitive (a near-passive swing), its gains run to hundreds: CGW course 36
//! of the issue-11 campaign had |K| up to 300 on its step 10, a touchdown 15 mm short of the
//! plan turned the front-toe impulse from the planned 0.37 into 3.5 N·s and the walker fell
//! back into a gap behind it. The correction of each control is therefore limited to
//! [`FEEDBACK_LIMIT_FRACTION`] of its range: the feedback still steers every ordinary step
//! (corrections there are a few per cent of the range) and cannot turn a plan into its opposite.

/// The largest correction |K (x - x*)| of a control, as a fraction of its range u_max - u_min.
pub const FEEDBACK_LIMIT_FRACTION: f64 = 0.25;

/// u = clip(u* + clamp(K (x - x*), ±limit (u_max - u_min)), u_min, u_max) into `u`, with `k`
/// row-major (n_u × n_x). `limit` is a fraction of each control's range (infinite: no trust
/// region). The slices must have matching sizes.
///
/// ```
/// use footfall_model::feedback::feedback_law;
/// let mut u = [0.0];
/// // 0.5 + 2 (1.1 - 1) = 0.7 within bounds [0, 1] and the trust region ±0.25
/// feedback_law(&[0.5], &[2.0], &[1.1], &[1.0], &[0.0], &[1.0], 0.25, &mut u);
/// assert!((u[0] - 0.7).abs() < 1e-12);
/// // a correction of 2 is cut to 0.25 of the range
/// feedback_law(&[0.5], &[2.0], &[2.0], &[1.0], &[0.0], &[1.0], 0.25, &mut u);
/// assert!((u[0] - 0.75).abs() < 1e-12);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn feedback_law(
    u_star: &[f64],
    k: &[f64],
    x: &[f64],
    x_star: &[f64],
    u_min: &[f64],
    u_max: &[f64],
    limit: f64,
    u: &mut [f64],
) {
    let nx = x_star.len();
    for (j, uj) in u.iter_mut().enumerate().take(u_star.len()) {
        // summed onto u* term by term: where the trust region does not bind, the same bits as
        // the plain law
        let mut v = u_star[j];
        for i in 0..nx {
            v += k[j * nx + i] * (x[i] - x_star[i]);
        }
        let r = limit * (u_max[j] - u_min[j]);
        if v - u_star[j] > r {
            v = u_star[j] + r;
        } else if v - u_star[j] < -r {
            v = u_star[j] - r;
        }
        *uj = v.clamp(u_min[j], u_max[j]);
    }
}
