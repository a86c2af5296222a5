//! The elevation map's classification: from the fused heights and the free-space ceilings to
//! the cell flags (ground, gap, unknown), the published heights and the perceived extent.

use super::*;

/// Cells on each side whose lowest ground a measured cell's ceiling is compared with for the
/// free rays' gap depth.
const FREE_NEIGHBOUR_CELLS: usize = 3;

/// Ground cells each side of a cell needs within the neighbour window for its dip below their
/// median to count ([`MapConfig::dip_gap_depth_m`]).
const DIP_SIDE_CELLS: usize = 3;

impl ElevationMap {
    /// Recompute the flags and the published heights and variances.
    pub(super) fn classify(&mut self) {
        let n = self.mean.len();
        let known: Vec<bool> = (0..n).map(|i| self.mean[i].is_finite()).collect();
        let (gap1, dipped1) = self.gap_pass(&known);
        let usable: Vec<bool> = (0..n).map(|i| known[i] && !gap1[i]).collect();
        let (mut gap, dipped) = self.gap_pass(&usable);
        // Unknown cells crossed by rays that join a gap belong to it.
        let joinable = |i: usize| !known[i] && self.ceiling[i] < f64::INFINITY;
        for i in 1..n {
            if !gap[i] && gap[i - 1] && joinable(i) {
                gap[i] = true;
            }
        }
        for i in (0..n.saturating_sub(1)).rev() {
            if !gap[i] && gap[i + 1] && joinable(i) {
                gap[i] = true;
            }
        }
        // the hysteresis: every cell that was a gap, by k (cells that left the grid dropped)
        let k0 = self.k0;
        self.held_gaps.retain(|&k| k >= k0 && k < k0 + n as i64);
        for i in (0..n).filter(|&i| gap[i] || dipped1[i] || dipped[i]) {
            self.held_gaps.insert(k0 + i as i64);
        }
        self.flags.resize(n, FLAG_UNKNOWN);
        self.out_h.resize(n, f64::NAN);
        self.out_var.resize(n, f64::NAN);
        for i in 0..n {
            let (f, h, v) = if gap[i] {
                (FLAG_GAP, f64::NAN, f64::NAN)
            } else if known[i] {
                (FLAG_GROUND, self.mean[i], self.var[i])
            } else {
                (FLAG_UNKNOWN, f64::NAN, f64::NAN)
            };
            self.flags[i] = f;
            self.out_h[i] = h;
            self.out_var[i] = v;
        }
    }

    /// Cells lying below the neighbouring ground on both sides, the ground being the `usable`
    /// cells: by more than `gap_depth_m` by their height (when known, else by their ceiling), or
    /// by more than `free_gap_depth_m` by their ceiling (a free ray passed there), or by more
    /// than `dip_gap_depth_m` (and [`DIP_SIGMAS`]) by their height below the median ground of
    /// each side's window, where ground was seen on both sides.
    ///
    /// Also returns the cells a dip made gaps. A cell that was a gap before stays one until
    /// its height is seen back at the ground's (the hysteresis of [`ElevationMap::classify`]).
    fn gap_pass(&self, usable: &[bool]) -> (Vec<bool>, Vec<bool>) {
        let n = usable.len();
        let w = ((self.cfg.neighbour_window_m / self.cfg.cell_m).ceil() as usize).max(1);
        let level = |range: &mut dyn Iterator<Item = usize>, nearest: Option<usize>| {
            let m = range
                .filter(|&j| usable[j])
                .map(|j| self.mean[j])
                .fold(f64::NEG_INFINITY, f64::max);
            if m > f64::NEG_INFINITY {
                Some(m)
            } else {
                nearest.map(|j| self.mean[j])
            }
        };
        // Nearest usable cell on each side.
        let mut left_near = vec![None; n];
        let mut last = None;
        for i in 0..n {
            left_near[i] = last;
            if usable[i] {
                last = Some(i);
            }
        }
        let mut right_near = vec![None; n];
        last = None;
        for i in (0..n).rev() {
            right_near[i] = last;
            if usable[i] {
                last = Some(i);
            }
        }
        let (d, free_d) = (self.cfg.gap_depth_m, self.cfg.free_gap_depth_m);
        let dip = self.cfg.dip_gap_depth_m;
        // the usable cell of least height among `range`
        let lowest = |range: &mut dyn Iterator<Item = usize>| {
            range
                .filter(|&j| usable[j])
                .map(|j| self.mean[j])
                .reduce(f64::min)
        };
        let near = FREE_NEIGHBOUR_CELLS;
        let mut dipped = vec![false; n];
        // the side windows' ground cells, one buffer for every cell's dip test
        let scratch = std::cell::RefCell::new(Vec::with_capacity(w));
        let gap = (0..n)
            .map(|i| {
                // A ray that passed well below a cell's measured height without a return there
                // overrules it (the height came from noisy spill-over, e.g. at a gap's wall).
                let probe = if self.mean[i].is_finite() {
                    self.mean[i].min(self.ceiling[i])
                } else {
                    self.ceiling[i]
                };
                if probe == f64::INFINITY {
                    return false;
                }
                let l = level(&mut (i.saturating_sub(w)..i), left_near[i]);
                let r = level(&mut (i + 1..(i + 1 + w).min(n)), right_near[i]);
                let (reference, both) = match (l, r) {
                    (Some(a), Some(b)) => (a.min(b), true),
                    (Some(a), None) | (None, Some(a)) => (a, false),
                    (None, None) => return probe == f64::NEG_INFINITY,
                };
                if probe < reference - d {
                    return true;
                }
                // A measured height below the ground on both sides (each side's median within
                // the window): rays that fell into a narrow gap and met its far wall. The
                // median, not the lowest: the far wall's hits pull one or two cells down
                // together, and each must not be measured against the other. A cell that was a
                // gap stays one until its height is seen back at the ground's, within half the
                // dip, DIP_SIGMAS of its own deviation within half the dip (a hit on the far
                // wall's top edge replaces a gap cell's height with a higher one and a fresh
                // variance; at the far end of what is seen, one side's ground comes and goes).
                let held = self.held_gaps.contains(&(self.k0 + i as i64));
                let side_median = |range: std::ops::Range<usize>| {
                    let mut side = scratch.borrow_mut();
                    side.clear();
                    side.extend(range.filter(|&j| usable[j]));
                    if side.len() < DIP_SIDE_CELLS {
                        return None;
                    }
                    let mid = side.len() / 2;
                    let (_, m, _) = side.select_nth_unstable_by(mid, |&a, &b| {
                        self.mean[a].total_cmp(&self.mean[b])
                    });
                    Some(*m)
                };
                let sides = match (both, self.mean[i].is_finite()) {
                    (true, true) => (
                        side_median(i.saturating_sub(w)..i),
                        side_median(i + 1..(i + 1 + w).min(n)),
                    ),
                    _ => (None, None),
                };
                let dips = match sides {
                    (Some(a), Some(b)) => {
                        let j = if self.mean[a] <= self.mean[b] { a } else { b };
                        let depth = self.mean[j] - self.mean[i];
                        let var = self.var[i] + self.var[j];
                        let sd = DIP_SIGMAS * self.var[i].sqrt();
                        (held && (depth > 0.5 * dip || sd > 0.5 * dip))
                            || (depth > dip && depth * depth > DIP_SIGMAS * DIP_SIGMAS * var)
                    }
                    _ => held,
                };
                if dips {
                    dipped[i] = true;
                    return true;
                }
                if !both {
                    return false;
                }
                // The free rays' smaller depth needs ground seen on both sides: at the far end
                // of what is seen, rays pass below the last ground over a step down's shadow.
                // A cell with a measured height (noisy spill-over from a gap's far wall, or the
                // top of a face the cell holds) is measured against the lowest ground right
                // next to it: spill-over raises the highest.
                if self.ceiling[i] == f64::INFINITY {
                    return false;
                }
                let reference = if self.mean[i].is_nan() {
                    reference
                } else {
                    match (
                        lowest(&mut (i.saturating_sub(near)..i)),
                        lowest(&mut (i + 1..(i + 1 + near).min(n))),
                    ) {
                        (Some(a), Some(b)) => a.min(b),
                        _ => return false,
                    }
                };
                self.ceiling[i] < reference - free_d
            })
            .collect();
        (gap, dipped)
    }

    /// Cells [first, last] that hold ground or a gap, as x boundaries.
    pub(super) fn flagged_extent(&self) -> Option<(f64, f64)> {
        let first = self.flags.iter().position(|&f| f != FLAG_UNKNOWN)?;
        let last = self.flags.iter().rposition(|&f| f != FLAG_UNKNOWN)?;
        Some((self.left_of(first), self.left_of(last + 1)))
    }
}
