//! Terrain features in one range scan: the points EKF SLAM uses as landmarks.
//!
//! A planar scan of a stepped profile sees line segments (ground, the front faces and tops of
//! boxes and steps, the far walls of gaps) and the places where they end. Two kinds of point
//! are well defined from any viewpoint and are what [`extract`] returns, in the sensor's body
//! frame (x forward along the body, z up; the mount pitch removed, the body pitch not):
//!
//! - **Corners**: two fitted lines meeting at more than [`FeatureConfig::corner_min_rad`] (the
//!   foot and the top of a box's front face, a step's edge, the far lip of a gap): their
//!   intersection, with its covariance from the two line fits.
//! - **Occluding edges**: a surface whose next ray passes beyond it ([`FeatureConfig::break_m`]
//!   farther, or with no return): the top back corner of a box, the near lip of a gap, the edge
//!   of a step down. The edge lies between the last hit and where the next ray crosses the
//!   surface's line; the midpoint, with that interval's uniform spread along the line.
//!
//! Segments come from split-and-merge over each run of consecutive hits: a run is split where a
//! point lies more than [`FeatureConfig::split_m`] from the chord of its ends, and each part is
//! fitted by total least squares.

/// How [`extract`] finds features.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeatureConfig {
    /// Consecutive hits farther apart than this end a run, m, and than
    /// [`FeatureConfig::break_spacing_factor`] times the spacing of the hits before them (far
    /// ground seen at a grazing angle has hits several centimetres apart).
    pub break_m: f64,
    pub break_spacing_factor: f64,
    /// Only hits this near the camera make features, m (the farthest rays graze the ground, and
    /// their hits' spacing and noise make edges and corners of nothing).
    pub max_range_m: f64,
    /// Features whose position standard deviation (the larger axis) exceeds this are dropped,
    /// m: a corner of two short, noisy segments says little and matches anything.
    pub max_std_m: f64,
    /// A run is split where a point lies farther than this from the chord of its ends, m.
    pub split_m: f64,
    /// Fewest hits a line segment is fitted to, and its shortest length, m.
    pub min_points: usize,
    pub min_length_m: f64,
    /// Two segments meet in a corner when their directions differ by more than this, rad, and
    /// by more than [`FeatureConfig::corner_sigmas`] standard deviations of the difference.
    pub corner_min_rad: f64,
    pub corner_sigmas: f64,
    /// A corner's intersection must lie this close to the hit the two segments share, m.
    pub corner_max_offset_m: f64,
    /// An occluding edge needs its surface's last hit this far inside the camera's range, m (a
    /// run that ends at the range limit ends for want of range, not at an edge).
    pub range_margin_m: f64,
    /// Floor of a line fit's residual standard deviation, m (a fit through few, nearly
    /// collinear points would otherwise claim a precision no ray has; about half the range
    /// noise, which is mostly across the ground at near range).
    pub residual_floor_m: f64,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig {
            break_m: 0.04,
            break_spacing_factor: 3.0,
            max_range_m: 2.6,
            max_std_m: 0.01,
            split_m: 0.012,
            min_points: 5,
            min_length_m: 0.03,
            corner_min_rad: 0.5,
            corner_sigmas: 5.0,
            corner_max_offset_m: 0.03,
            range_margin_m: 0.25,
            residual_floor_m: 2e-3,
        }
    }
}

/// What a feature is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureKind {
    Corner,
    OccludingEdge,
}

/// One feature: a point in the sensor's body frame with its covariance.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Feature {
    pub kind: FeatureKind,
    /// Position in the body frame (x forward, z up), m.
    pub m: [f64; 2],
    /// Its covariance, m² (row-major 2 × 2, symmetric).
    pub cov: [f64; 4],
}

/// A fitted line: unit direction `t`, through `c`, with the variances of its offset along the
/// normal and of its angle.
#[derive(Debug, Clone, Copy)]
struct Line {
    c: [f64; 2],
    t: [f64; 2],
    var_offset: f64,
    var_angle: f64,
    /// First and last fitted hit.
    ends: [[f64; 2]; 2],
}

/// Total least squares through `pts` (at least two).
fn fit(pts: &[[f64; 2]], floor: f64) -> Line {
    let n = pts.len() as f64;
    let (mut cx, mut cz) = (0.0, 0.0);
    for p in pts {
        cx += p[0];
        cz += p[1];
    }
    let c = [cx / n, cz / n];
    let (mut sxx, mut sxz, mut szz) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dz) = (p[0] - c[0], p[1] - c[1]);
        sxx += dx * dx;
        sxz += dx * dz;
        szz += dz * dz;
    }
    // principal direction of the scatter
    let angle = 0.5 * (2.0 * sxz).atan2(sxx - szz);
    let t = [angle.cos(), angle.sin()];
    let nrm = [-t[1], t[0]];
    let (mut along2, mut res2) = (0.0, 0.0);
    for p in pts {
        let (dx, dz) = (p[0] - c[0], p[1] - c[1]);
        along2 += (dx * t[0] + dz * t[1]).powi(2);
        res2 += (dx * nrm[0] + dz * nrm[1]).powi(2);
    }
    let dof = (n - 2.0).max(1.0);
    let var_res = (res2 / dof).max(floor * floor);
    Line {
        c,
        t,
        var_offset: var_res / n,
        var_angle: var_res / along2.max(1e-12),
        ends: [pts[0], pts[pts.len() - 1]],
    }
}

/// Where `a` and `b` meet, if they are not parallel.
fn intersect(a_c: [f64; 2], a_t: [f64; 2], b_c: [f64; 2], b_t: [f64; 2]) -> Option<[f64; 2]> {
    let det = a_t[0] * (-b_t[1]) - a_t[1] * (-b_t[0]);
    if det.abs() < 1e-9 {
        return None;
    }
    let (rx, rz) = (b_c[0] - a_c[0], b_c[1] - a_c[1]);
    let s = (rx * (-b_t[1]) - rz * (-b_t[0])) / det;
    Some([a_c[0] + s * a_t[0], a_c[1] + s * a_t[1]])
}

/// The line turned by `da` about its centre and moved by `dn` along its normal.
fn perturbed(l: &Line, dn: f64, da: f64) -> ([f64; 2], [f64; 2]) {
    let (s, co) = da.sin_cos();
    let t = [l.t[0] * co - l.t[1] * s, l.t[0] * s + l.t[1] * co];
    let nrm = [-l.t[1], l.t[0]];
    ([l.c[0] + dn * nrm[0], l.c[1] + dn * nrm[1]], t)
}

/// The corner of `a` and `b` with its covariance (the line parameters' variances pushed
/// through the intersection by central differences; the two fits are independent).
fn corner(a: &Line, b: &Line) -> Option<Feature> {
    let p = intersect(a.c, a.t, b.c, b.t)?;
    let mut cov = [0.0; 4];
    let sd = [
        a.var_offset.sqrt(),
        a.var_angle.sqrt(),
        b.var_offset.sqrt(),
        b.var_angle.sqrt(),
    ];
    for (i, s) in sd.iter().enumerate() {
        let h = s.max(1e-9);
        let at = |sign: f64| {
            let mut d = [0.0; 4];
            d[i] = sign * h;
            let (ac, at) = perturbed(a, d[0], d[1]);
            let (bc, bt) = perturbed(b, d[2], d[3]);
            intersect(ac, at, bc, bt)
        };
        let (plus, minus) = (at(1.0)?, at(-1.0)?);
        // column of the Jacobian times the parameter's standard deviation
        let g = [
            (plus[0] - minus[0]) / (2.0 * h) * s,
            (plus[1] - minus[1]) / (2.0 * h) * s,
        ];
        cov[0] += g[0] * g[0];
        cov[1] += g[0] * g[1];
        cov[3] += g[1] * g[1];
    }
    cov[2] = cov[1];
    Some(Feature {
        kind: FeatureKind::Corner,
        m: p,
        cov,
    })
}

/// Split-and-merge of one run of hits into segments of at least `min_points`.
fn split(pts: &[[f64; 2]], cfg: &FeatureConfig, out: &mut Vec<(usize, usize)>, offset: usize) {
    let n = pts.len();
    if n < 2 {
        return;
    }
    let (a, b) = (pts[0], pts[n - 1]);
    let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dz * dz).sqrt().max(1e-12);
    let (mut worst, mut at) = (0.0, 0);
    for (i, p) in pts.iter().enumerate().take(n - 1).skip(1) {
        let d = ((p[0] - a[0]) * dz - (p[1] - a[1]) * dx).abs() / len;
        if d > worst {
            worst = d;
            at = i;
        }
    }
    if worst > cfg.split_m {
        split(&pts[..=at], cfg, out, offset);
        split(&pts[at..], cfg, out, offset + at);
    } else if n >= cfg.min_points && len >= cfg.min_length_m {
        out.push((offset, offset + n - 1));
    }
}

/// The features of one scan: `angles` in the sensor frame and `ranges` (`+inf`: no return) as
/// [`crate::Scan`] holds them, `mount_pitch_rad` the camera's pitch below the body's axis,
/// `range_max_m` its range. Rays with a non-finite angle or a NaN or negative range are
/// treated as no return (the caller rejects such scans before).
pub fn extract(
    angles: &[f64],
    ranges: &[f64],
    mount_pitch_rad: f64,
    range_max_m: f64,
    cfg: &FeatureConfig,
) -> Vec<Feature> {
    // hits in the body frame, in ray order; None for no return
    let pts: Vec<Option<[f64; 2]>> = angles
        .iter()
        .zip(ranges)
        .map(|(&a, &r)| {
            (a.is_finite() && r.is_finite() && r >= 0.0 && r <= cfg.max_range_m).then(|| {
                let th = a - mount_pitch_rad;
                [r * th.cos(), r * th.sin()]
            })
        })
        .collect();
    let dist = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let mut features = Vec::new();
    let mut i = 0;
    while i < pts.len() {
        let Some(first) = pts[i] else {
            i += 1;
            continue;
        };
        // one run of hits, each within break_m of the one before
        let mut run = vec![first];
        let mut j = i + 1;
        while j < pts.len() {
            match pts[j] {
                Some(p) if dist(p, run[run.len() - 1]) <= break_after(&run, cfg) => run.push(p),
                _ => break,
            }
            j += 1;
        }
        let mut segs = Vec::new();
        split(&run, cfg, &mut segs, 0);
        // a hit two segments share is the corner's nearest and belongs to either surface or
        // to neither (the ray grazed the corner): neither fit takes it
        let lines: Vec<(usize, usize, Line)> = segs
            .iter()
            .enumerate()
            .map(|(k, &(a, b))| {
                let from = a + usize::from(k > 0 && segs[k - 1].1 == a);
                let to = b - usize::from(k + 1 < segs.len() && segs[k + 1].0 == b);
                let pts = if to > from {
                    &run[from..=to]
                } else {
                    &run[a..=b]
                };
                (a, b, fit(pts, cfg.residual_floor_m))
            })
            .collect();
        for w in lines.windows(2) {
            let ((_, a_end, la), (b_start, _, lb)) = (&w[0], &w[1]);
            if a_end != b_start {
                continue; // a short piece between them was dropped: no shared corner
            }
            let cos = (la.t[0] * lb.t[0] + la.t[1] * lb.t[1]).abs().min(1.0);
            let turn = cos.acos();
            if turn <= cfg.corner_min_rad
                || turn <= cfg.corner_sigmas * (la.var_angle + lb.var_angle).sqrt()
            {
                continue;
            }
            if let Some(f) = corner(la, lb) {
                if dist(f.m, run[*a_end]) <= cfg.corner_max_offset_m {
                    features.push(f);
                }
            }
        }
        // the run's far end: an occluding edge when the next ray passes beyond its surface
        let last = run[run.len() - 1];
        let end_range = (last[0] * last[0] + last[1] * last[1]).sqrt();
        // the next ray: no return (within the camera's range: a gap), or a hit beyond the
        // surface's continuation (a range jump larger than the run's spacing allows)
        let next_range = ranges.get(j).copied().unwrap_or(f64::NAN);
        let ends_at_edge = j < pts.len()
            && end_range < range_max_m.min(cfg.max_range_m) - cfg.range_margin_m
            && (next_range.is_infinite() || next_range > end_range + break_after(&run, cfg));
        if let (true, Some((_, b, l))) = (ends_at_edge, lines.last()) {
            if *b == run.len() - 1 {
                if let Some(f) = occluding_edge(l, last, angles[j] - mount_pitch_rad) {
                    features.push(f);
                }
            }
        }
        i = j;
    }
    features.retain(|f| {
        // the larger eigenvalue of the 2 × 2 covariance
        let (a, b, d) = (f.cov[0], f.cov[1], f.cov[3]);
        let big = 0.5 * (a + d) + (0.25 * (a - d).powi(2) + b * b).sqrt();
        big.is_finite() && big <= cfg.max_std_m.powi(2)
    });
    features
}

/// How far the next hit may lie from the last of `run` and still continue it.
fn break_after(run: &[[f64; 2]], cfg: &FeatureConfig) -> f64 {
    let n = run.len();
    if n < 2 {
        return cfg.break_m;
    }
    // the median of the last three spacings
    let mut d: Vec<f64> = run[n.saturating_sub(4)..]
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .collect();
    d.sort_by(f64::total_cmp);
    cfg.break_m.max(cfg.break_spacing_factor * d[d.len() / 2])
}

/// The edge of the surface `l` whose last hit is `last`, the next ray (body-frame angle `next`)
/// passing beyond it: halfway between the hit and where that ray crosses the line.
fn occluding_edge(l: &Line, last: [f64; 2], next: f64) -> Option<Feature> {
    let ray = [next.cos(), next.sin()];
    let q = intersect([0.0, 0.0], ray, l.c, l.t)?;
    // the crossing must lie beyond the hit along the surface, and not far (a ray nearly
    // parallel to the surface crosses it anywhere)
    let span = (q[0] - last[0]) * l.t[0] + (q[1] - last[1]) * l.t[1];
    let along_run = (last[0] - l.ends[0][0]) * l.t[0] + (last[1] - l.ends[0][1]) * l.t[1];
    if span * along_run <= 0.0 || span.is_nan() || span.abs() > 0.05 {
        return None;
    }
    let m = [0.5 * (last[0] + q[0]), 0.5 * (last[1] + q[1])];
    // uniform over the interval along t, the fit's offset across it
    let var_t = span * span / 12.0;
    let var_n = l.var_offset + l.var_angle * ((m[0] - l.c[0]).powi(2) + (m[1] - l.c[1]).powi(2));
    let nrm = [-l.t[1], l.t[0]];
    let cov = [
        var_t * l.t[0] * l.t[0] + var_n * nrm[0] * nrm[0],
        var_t * l.t[0] * l.t[1] + var_n * nrm[0] * nrm[1],
        var_t * l.t[0] * l.t[1] + var_n * nrm[0] * nrm[1],
        var_t * l.t[1] * l.t[1] + var_n * nrm[1] * nrm[1],
    ];
    Some(Feature {
        kind: FeatureKind::OccludingEdge,
        m,
        cov,
    })
}
