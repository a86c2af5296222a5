//! The elevation map's profile extraction: the walkable [`Terrain`] polyline made from the
//! classified cells (filtered heights, vertical faces at steps, simplification).

use footfall_model::terrain::Terrain;

use super::*;

impl ElevationMap {
    /// Published heights for the profile (NaN off the ground): a 3-cell median over
    /// neighbouring ground cells removes one-cell spikes (noisy spill-over at edges); then edges
    /// smeared over a cell or two by noise are sharpened: a cell between neighbours that differ
    /// by more than the step threshold, where that difference is more than twice the change on
    /// either side beyond them (a step, not a ramp), takes the height of the nearer neighbour.
    fn filtered_heights(&self) -> Vec<f64> {
        let n = self.out_h.len();
        let g = |i: usize| self.flags[i] == FLAG_GROUND;
        let med: Vec<f64> = (0..n)
            .map(|i| {
                if !g(i) || i == 0 || i + 1 >= n || !g(i - 1) || !g(i + 1) {
                    return self.out_h[i];
                }
                let mut v = [self.out_h[i - 1], self.out_h[i], self.out_h[i + 1]];
                v.sort_by(f64::total_cmp);
                v[1]
            })
            .collect();
        let ground = |i: isize| -> Option<f64> {
            (i >= 0 && (i as usize) < n && g(i as usize)).then(|| med[i as usize])
        };
        let step = self.cfg.step_threshold_m;
        (0..n)
            .map(|i| {
                let k = i as isize;
                let (Some(h), Some(a), Some(b)) = (ground(k), ground(k - 1), ground(k + 1)) else {
                    return med[i];
                };
                let jump = (b - a).abs();
                let outer_l = ground(k - 2).map_or(0.0, |c| (a - c).abs());
                let outer_r = ground(k + 2).map_or(0.0, |c| (c - b).abs());
                if jump > step && jump > 2.0 * outer_l.max(outer_r) {
                    if (h - a).abs() <= (h - b).abs() {
                        a
                    } else {
                        b
                    }
                } else {
                    h
                }
            })
            .collect()
    }

    /// The terrain over the extent with `left` before it and `right` after it (flat
    /// continuation where `None`). `None` without an extent or without any ground.
    pub(super) fn build_terrain(
        &self,
        left: Option<&Terrain>,
        right: Option<&Terrain>,
    ) -> Option<Terrain> {
        let (e0, e1) = self.extent?;
        let n = self.flags.len();
        let lo = self.index_of(e0 + 0.25 * self.cfg.cell_m).unwrap_or(0);
        let hi = self
            .index_of(e1 - 0.25 * self.cfg.cell_m)
            .unwrap_or(n.saturating_sub(1));
        let ground: Vec<usize> = (lo..=hi.min(n.saturating_sub(1)))
            .filter(|&i| self.flags[i] == FLAG_GROUND)
            .collect();
        let hs = self.filtered_heights();
        let first_h = hs[*ground.first()?];
        let last_h = hs[*ground.last()?];
        let step = self.cfg.step_threshold_m;
        let sd = |i: usize| self.out_var[i].max(0.0).sqrt();

        // (x, z, fixed, extra tolerance): fixed points survive the simplification; a mapped
        // point also needs to stick out by twice its standard deviation.
        let mut pts: Vec<(f64, f64, bool, f64)> = Vec::new();
        let mut gaps: Vec<[f64; 2]> = Vec::new();

        // Before the extent.
        let left_h_at_e0 = match left {
            Some(known) => {
                for q in &known.profile {
                    if q[0] < e0 {
                        pts.push((q[0], known.height(q[0]), true, 0.0));
                    }
                }
                for g in &known.gaps {
                    let g1 = g[1].min(e0);
                    if g[0] < g1 {
                        gaps.push([g[0], g1]);
                    }
                }
                known.height(e0)
            }
            None => first_h,
        };
        let starts_with_gap = self.flags[lo] == FLAG_GAP;
        if !starts_with_gap && (left_h_at_e0 - first_h).abs() > step && left.is_some() {
            pts.push((e0, left_h_at_e0, true, 0.0));
            pts.push((e0, first_h, true, 0.0));
        }

        // The extent: ground cells, faces between them, gaps with their lips.
        let mut prev: Option<(usize, f64)> = None; // last ground cell and height
        let mut i = lo;
        while i <= hi && i < n {
            match self.flags[i] {
                FLAG_GROUND => {
                    let h = hs[i];
                    if let Some((j, hp)) = prev {
                        // Noise between two poorly seen cells is no face; a cell that mixes two
                        // surfaces (its variance inflated) next to a well seen one still is.
                        if (h - hp).abs() > step + 2.0 * std::f64::consts::SQRT_2 * sd(i).min(sd(j))
                        {
                            // The face hugs the higher side: the top's observed end.
                            let xb = if hp > h {
                                self.left_of(j + 1)
                            } else {
                                self.left_of(i)
                            };
                            pts.push((xb, hp, true, 0.0));
                            pts.push((xb, h, true, 0.0));
                        }
                    }
                    pts.push((self.centre_of(i), h, false, 2.0 * sd(i)));
                    prev = Some((i, h));
                    i += 1;
                }
                FLAG_GAP => {
                    let a = i;
                    while i <= hi && i < n && self.flags[i] == FLAG_GAP {
                        i += 1;
                    }
                    let (x0, x1) = (self.left_of(a), self.left_of(i));
                    let lip_l = prev.map_or(left_h_at_e0, |p| p.1);
                    let next = (i..=hi.min(n - 1)).find(|&k| self.flags[k] == FLAG_GROUND);
                    let lip_r = match next {
                        Some(k) => hs[k],
                        None => match right {
                            Some(known) => known.height(x1),
                            None => lip_l,
                        },
                    };
                    pts.push((x0, lip_l, true, 0.0));
                    pts.push((x1, lip_r, true, 0.0));
                    gaps.push([x0, x1]);
                    prev = None;
                }
                _ => i += 1,
            }
        }

        // After the extent.
        if let Some(known) = right {
            let ends_with_gap = self.flags[hi.min(n - 1)] == FLAG_GAP;
            let h_k = known.height(e1);
            if !ends_with_gap && (h_k - last_h).abs() > step {
                pts.push((e1, last_h, true, 0.0));
                pts.push((e1, h_k, true, 0.0));
            }
            for q in &known.profile {
                if q[0] > e1 {
                    pts.push((q[0], known.height(q[0]), true, 0.0));
                }
            }
            for g in &known.gaps {
                let g0 = g[0].max(e1);
                if g0 < g[1] {
                    gaps.push([g0, g[1]]);
                }
            }
        }

        let profile = simplify(&pts, self.cfg.simplify_tol_m);
        gaps.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut merged: Vec<[f64; 2]> = Vec::new();
        for g in gaps {
            match merged.last_mut() {
                Some(m) if g[0] <= m[1] => m[1] = m[1].max(g[1]),
                _ => merged.push(g),
            }
        }
        Some(Terrain {
            name: "perceived".into(),
            profile,
            gaps: merged,
            slope: 0.0,
            cost: None,
        })
    }
}

/// Points in x order to a valid profile: non-fixed points within `tol` plus their own extra
/// tolerance (vertically) of the line through the neighbours kept are dropped (Douglas–Peucker between fixed points),
/// x made non-decreasing, at most two points per x, at least two points.
fn simplify(pts: &[(f64, f64, bool, f64)], tol: f64) -> Vec<[f64; 2]> {
    let n = pts.len();
    let mut keep = vec![false; n];
    if n > 0 {
        keep[0] = true;
        keep[n - 1] = true;
    }
    for (k, p) in pts.iter().enumerate() {
        if p.2 {
            keep[k] = true;
        }
    }
    // Douglas–Peucker on each run between kept points.
    let anchors: Vec<usize> = (0..n).filter(|&k| keep[k]).collect();
    for w in anchors.windows(2) {
        let mut stack = vec![(w[0], w[1])];
        while let Some((a, b)) = stack.pop() {
            if b <= a + 1 {
                continue;
            }
            let (xa, za, _, _) = pts[a];
            let (xb, zb, _, _) = pts[b];
            let mut worst = (0.0, a);
            for (k, &(x, z, _, extra)) in pts.iter().enumerate().take(b).skip(a + 1) {
                let line = if xb > xa {
                    za + (zb - za) * (x - xa) / (xb - xa)
                } else {
                    za
                };
                // Excess over the point's own tolerance.
                let e = (z - line).abs() - extra;
                if e > worst.0 {
                    worst = (e, k);
                }
            }
            if worst.0 > tol {
                keep[worst.1] = true;
                stack.push((a, worst.1));
                stack.push((worst.1, b));
            }
        }
    }
    let mut out: Vec<[f64; 2]> = Vec::new();
    for (k, p) in pts.iter().enumerate() {
        if !(keep[k] && p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        let mut x = p.0;
        if let Some(last) = out.last() {
            x = x.max(last[0]);
        }
        let len = out.len();
        if len >= 2 && out[len - 1][0] == x && out[len - 2][0] == x {
            // A third point at one x: the middle one goes.
            out[len - 1] = [x, p.1];
            continue;
        }
        out.push([x, p.1]);
    }
    match out.len() {
        0 => vec![[0.0, 0.0], [1.0, 0.0]],
        1 => {
            let [x, z] = out[0];
            vec![[x, z], [x + 1.0, z]]
        }
        _ => out,
    }
}
