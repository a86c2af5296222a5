//! The elevation map: a 1-D grid along x of fused ground heights with their variance, gap
//! evidence, and the walkable [`Terrain`] and terrain-cost cloud made from it (thesis §1.1,
//! §4.2, §7.3.2; the per-cell fusion follows Fankhauser et al.'s robot-centric elevation mapping).
//!
//! Each scan ray contributes two kinds of evidence:
//!
//! * **Hits.** The end point of a returning ray measures the height of the cell it falls in. The
//!   cell's height is a scalar Kalman filter: a measurement close to the estimate (Mahalanobis
//!   distance below [`MapConfig::mahalanobis_threshold`]) is fused; a much higher one replaces
//!   it (the map keeps the top surface: a box top wins over hits on its front face); a much
//!   lower one is dropped but inflates the variance ([`MapConfig::multi_height_noise_m2`]), so a
//!   consistently lower surface takes over eventually. The measurement variance comes from the
//!   range noise along the ray and, optionally, the sensor pose uncertainty ([`PoseStd`]),
//!   linearized with the local slope of the map.
//! * **Free space.** A ray passes through the cells before its end point without touching
//!   anything, so the ground there is below the ray: each cell keeps the lowest such ray height
//!   (its *ceiling*). Where rays pass well below the ground level on both sides without a
//!   return (more than [`MapConfig::gap_depth_m`] below the neighbouring ground), there is no
//!   ground: a gap. A cell whose measured height lies that far below both neighbours (a ray
//!   that fell into a gap and hit its far wall) is a gap too, and unseen cells that join a gap
//!   to its lips belong to it.
//!
//! The map grid is anchored once (cell k spans `[anchor + k dx, anchor + (k + 1) dx)`) and grows
//! in either direction as the sensor sees new ground, up to [`MapConfig::max_cells`] (the cells
//! farthest from the newest scan are dropped beyond that).

use footfall_model::terrain::Terrain;
use footfall_model::terrain_cost::{CostCloud, DeriveParams};

use crate::camera::{ray_direction, Camera, Scan, SensorPose};
use crate::PerceptionError;

/// Cell flag: nothing known.
pub const FLAG_UNKNOWN: u8 = 0;
/// Cell flag: ground with a height estimate.
pub const FLAG_GROUND: u8 = 1;
/// Cell flag: a gap (no ground).
pub const FLAG_GAP: u8 = 2;

/// Most cells [`ElevationMap::from_cells`] accepts whatever the configuration says.
pub const MAX_CELLS: usize = 10_000_000;

/// Standard deviations of the sensor pose a scan is placed with.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PoseStd {
    pub x_m: f64,
    pub z_m: f64,
    pub pitch_rad: f64,
}

/// What [`ElevationMap::to_terrain`] assumes ahead of (beyond the far end of) the perceived
/// extent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Ahead {
    /// Flat ground continuing at the last mapped height.
    #[default]
    Flat,
    /// The `known` terrain passed to [`ElevationMap::to_terrain`].
    Known,
}

/// Elevation-map settings. Non-finite or out-of-range values are replaced by the defaults in
/// [`ElevationMap::new`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapConfig {
    /// Cell size, m (default 0.02).
    pub cell_m: f64,
    /// Most cells the grid holds (default 50 000: 1 km at 2 cm).
    pub max_cells: usize,
    /// Standard deviation added to every height measurement, m (default 0.001), so exact
    /// (noise-free) scans still give a positive variance.
    pub min_height_std_m: f64,
    /// Sensor pose uncertainty used by [`ElevationMap::integrate`] (default 0: exact pose).
    pub pose_std: PoseStd,
    /// Smallest cell variance, m² (default 1e-10).
    pub variance_floor_m2: f64,
    /// Mahalanobis distance (in standard deviations) within which a measurement is fused with
    /// the cell's estimate (default 4).
    pub mahalanobis_threshold: f64,
    /// Variance added to a cell when a measurement far below its estimate is dropped, m²
    /// (default 1e-6).
    pub multi_height_noise_m2: f64,
    /// How far below the neighbouring ground a free ray or a measured height must be for a gap,
    /// m (default 0.05).
    pub gap_depth_m: f64,
    /// Half-width of the neighbourhood whose highest ground is a cell's neighbouring level on
    /// each side, m (default 0.2).
    pub neighbour_window_m: f64,
    /// Height jump between neighbouring mapped cells that becomes a vertical face, m (default
    /// 0.01).
    pub step_threshold_m: f64,
    /// Vertical tolerance of the profile simplification, m (default 0.003): mapped points
    /// within it of a straight line are merged, so flat ground has no spurious corners.
    pub simplify_tol_m: f64,
    /// A published cell height changing by more than this makes
    /// [`ElevationMap::integrate`] report a change, m (default 0.005).
    pub change_threshold_m: f64,
    /// Extra terrain cost on unseen cells inside the perceived extent (default 0.5).
    pub unknown_cost: f64,
    /// What to assume beyond the far end of the perceived extent (default [`Ahead::Flat`]).
    pub ahead: Ahead,
}

impl Default for MapConfig {
    fn default() -> Self {
        MapConfig {
            cell_m: 0.02,
            max_cells: 50_000,
            min_height_std_m: 0.001,
            pose_std: PoseStd::default(),
            variance_floor_m2: 1e-10,
            mahalanobis_threshold: 4.0,
            multi_height_noise_m2: 1e-6,
            gap_depth_m: 0.05,
            neighbour_window_m: 0.2,
            step_threshold_m: 0.01,
            simplify_tol_m: 0.003,
            change_threshold_m: 0.005,
            unknown_cost: 0.5,
            ahead: Ahead::Flat,
        }
    }
}

impl MapConfig {
    /// Replace unusable values by the defaults.
    fn sanitized(mut self) -> MapConfig {
        let d = MapConfig::default();
        let fix = |v: &mut f64, dv: f64, positive: bool| {
            if !(v.is_finite() && (*v > 0.0 || (!positive && *v >= 0.0))) {
                *v = dv;
            }
        };
        fix(&mut self.cell_m, d.cell_m, true);
        fix(&mut self.min_height_std_m, d.min_height_std_m, false);
        fix(&mut self.variance_floor_m2, d.variance_floor_m2, false);
        fix(
            &mut self.mahalanobis_threshold,
            d.mahalanobis_threshold,
            true,
        );
        fix(
            &mut self.multi_height_noise_m2,
            d.multi_height_noise_m2,
            false,
        );
        fix(&mut self.gap_depth_m, d.gap_depth_m, true);
        fix(&mut self.neighbour_window_m, d.neighbour_window_m, true);
        fix(&mut self.step_threshold_m, d.step_threshold_m, true);
        fix(&mut self.simplify_tol_m, d.simplify_tol_m, false);
        fix(&mut self.change_threshold_m, d.change_threshold_m, false);
        fix(&mut self.unknown_cost, d.unknown_cost, false);
        fix(&mut self.pose_std.x_m, 0.0, false);
        fix(&mut self.pose_std.z_m, 0.0, false);
        fix(&mut self.pose_std.pitch_rad, 0.0, false);
        self.max_cells = self.max_cells.clamp(1, MAX_CELLS);
        self
    }
}

/// The elevation map. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationMap {
    cfg: MapConfig,
    /// Cell k spans `[anchor + k dx, anchor + (k + 1) dx)`; `cells[i]` is cell `k0 + i`.
    anchor: f64,
    k0: i64,
    /// Kalman height estimate and variance (NaN: no hit yet).
    mean: Vec<f64>,
    var: Vec<f64>,
    hits: Vec<u32>,
    /// Lowest height of a ray that passed through the cell without a return there
    /// (+inf: none; -inf: a gap given by [`ElevationMap::from_cells`]).
    ceiling: Vec<f64>,
    /// Classification and published heights / variances (recomputed after each change).
    flags: Vec<u8>,
    out_h: Vec<f64>,
    out_var: Vec<f64>,
    extent: Option<(f64, f64)>,
}

/// One usable ray of a scan, in the world frame.
struct Ray {
    dir: (f64, f64),
    /// Range to the end point: the hit, or the camera's range for no return.
    r: f64,
    hit: bool,
    /// World angle of the ray from +x, counter-clockwise (for the variance model).
    theta: f64,
}

impl ElevationMap {
    /// An empty map (unusable settings replaced by the defaults).
    pub fn new(cfg: MapConfig) -> Self {
        ElevationMap {
            cfg: cfg.sanitized(),
            anchor: 0.0,
            k0: 0,
            mean: Vec::new(),
            var: Vec::new(),
            hits: Vec::new(),
            ceiling: Vec::new(),
            flags: Vec::new(),
            out_h: Vec::new(),
            out_var: Vec::new(),
            extent: None,
        }
    }

    /// The map a `terrain/map` message describes: `x0` is the centre of cell 0, `dx` the cell
    /// size, and per cell a height, a variance and a flag ([`FLAG_UNKNOWN`], [`FLAG_GROUND`],
    /// [`FLAG_GAP`]); heights and variances of non-ground cells are ignored (any value).
    /// `extent` is the perceived extent. `cfg.cell_m` is replaced by `dx`.
    ///
    /// Errors: a `dx` that is not positive and finite, a non-finite or huge (|x0| > 1e9) `x0`,
    /// lengths that differ, more than `cfg.max_cells` (or [`MAX_CELLS`]) cells, a ground cell
    /// whose height is not finite or whose variance is not finite and >= 0, an unknown flag, or
    /// an extent that is not finite, reversed, or outside the grid by more than a cell.
    pub fn from_cells(
        cfg: MapConfig,
        x0: f64,
        dx: f64,
        heights: &[f64],
        variances: &[f64],
        flags: &[u8],
        extent: Option<(f64, f64)>,
    ) -> Result<Self, PerceptionError> {
        if !(dx.is_finite() && dx > 0.0) {
            return Err(PerceptionError::CellSize(dx));
        }
        if !(x0.is_finite() && x0.abs() <= 1e9) {
            return Err(PerceptionError::Origin(x0));
        }
        let n = heights.len();
        for (field, got) in [("variances", variances.len()), ("flags", flags.len())] {
            if got != n {
                return Err(PerceptionError::Length {
                    field,
                    got,
                    expected: n,
                });
            }
        }
        let mut cfg = cfg.sanitized();
        if n > cfg.max_cells {
            return Err(PerceptionError::TooManyCells {
                got: n,
                max: cfg.max_cells,
            });
        }
        let lo = x0 - 0.5 * dx;
        let hi = lo + n as f64 * dx;
        if !hi.is_finite() {
            return Err(PerceptionError::Origin(x0));
        }
        for (index, ((&h, &v), &f)) in heights.iter().zip(variances).zip(flags).enumerate() {
            let reason = match f {
                FLAG_GROUND if !h.is_finite() => format!("ground height must be finite, got {h}"),
                FLAG_GROUND if !(v.is_finite() && v >= 0.0) => {
                    format!("ground variance must be finite and >= 0, got {v}")
                }
                FLAG_UNKNOWN | FLAG_GROUND | FLAG_GAP => continue,
                _ => format!("unknown flag {f} (0 unknown, 1 ground, 2 gap)"),
            };
            return Err(PerceptionError::BadCell { index, reason });
        }
        if let Some((e0, e1)) = extent {
            let reason = if !(e0.is_finite() && e1.is_finite()) {
                Some(format!("must be finite, got [{e0}, {e1}]"))
            } else if e0 > e1 {
                Some(format!("is reversed: [{e0}, {e1}]"))
            } else if e0 < lo - dx || e1 > hi + dx {
                Some(format!(
                    "[{e0}, {e1}] lies outside the grid [{lo}, {hi}] by more than a cell"
                ))
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(PerceptionError::BadExtent { reason });
            }
        }
        cfg.cell_m = dx;
        let mut map = ElevationMap::new(cfg);
        map.cfg.cell_m = dx;
        map.anchor = lo;
        map.k0 = 0;
        map.mean = vec![f64::NAN; n];
        map.var = vec![f64::NAN; n];
        map.hits = vec![0; n];
        map.ceiling = vec![f64::INFINITY; n];
        for i in 0..n {
            match flags[i] {
                FLAG_GROUND => {
                    map.mean[i] = heights[i];
                    map.var[i] = variances[i].max(map.cfg.variance_floor_m2);
                    map.hits[i] = 1;
                }
                FLAG_GAP => map.ceiling[i] = f64::NEG_INFINITY,
                _ => {}
            }
        }
        map.classify();
        map.extent = match (extent, map.flagged_extent()) {
            (Some((a, b)), Some((c, d))) => Some((a.min(c), b.max(d))),
            (e, f) => e.or(f),
        };
        Ok(map)
    }

    /// The settings in use (after sanitizing).
    pub fn config(&self) -> &MapConfig {
        &self.cfg
    }

    /// Fuse one scan taken from `pose` with `cam`, the pose uncertainty taken from
    /// [`MapConfig::pose_std`]. Returns true when the published map changed noticeably: a cell
    /// changed its flag, or a ground cell's height moved by more than
    /// [`MapConfig::change_threshold_m`].
    ///
    /// Rays with a non-finite angle, a NaN or negative range, or a finite range beyond
    /// `cam.range_max_m` (plus five noise standard deviations) are skipped; a non-finite pose
    /// skips the scan.
    pub fn integrate(&mut self, scan: &Scan, pose: &SensorPose, cam: &Camera) -> bool {
        let std = self.cfg.pose_std;
        self.integrate_with_pose_std(scan, pose, &std, cam)
    }

    /// [`ElevationMap::integrate`] with an explicit pose uncertainty for this scan (e.g. from the
    /// state estimate's covariance).
    pub fn integrate_with_pose_std(
        &mut self,
        scan: &Scan,
        pose: &SensorPose,
        pose_std: &PoseStd,
        cam: &Camera,
    ) -> bool {
        if !(pose.x.is_finite() && pose.z.is_finite() && pose.pitch_rad.is_finite()) {
            return false;
        }
        if !(pose.x.abs() < 1e9 && pose.z.abs() < 1e9) {
            return false;
        }
        let noise = if cam.noise_std_m.is_finite() && cam.noise_std_m > 0.0 {
            cam.noise_std_m
        } else {
            0.0
        };
        let range_max = if cam.range_max_m.is_finite() && cam.range_max_m > 0.0 {
            cam.range_max_m.min(1e4)
        } else {
            0.0
        };
        let r_limit = range_max + 5.0 * noise + 1e-9;
        let rays: Vec<Ray> = scan
            .angles
            .iter()
            .zip(&scan.ranges)
            .filter_map(|(&a, &r)| {
                if !a.is_finite() || r.is_nan() || r < 0.0 {
                    return None;
                }
                let dir = ray_direction(pose, cam, a);
                let theta = dir.1.atan2(dir.0);
                if r.is_finite() {
                    (r <= r_limit).then_some(Ray {
                        dir,
                        r,
                        hit: true,
                        theta,
                    })
                } else {
                    (range_max > 0.0).then_some(Ray {
                        dir,
                        r: range_max,
                        hit: false,
                        theta,
                    })
                }
            })
            .collect();
        if rays.is_empty() {
            return false;
        }

        // Grow the grid to hold every ray's footprint.
        if self.mean.is_empty() {
            self.anchor = 0.0;
            self.k0 = self.cell_of(pose.x);
        }
        let (mut xlo, mut xhi) = (pose.x, pose.x);
        for ray in &rays {
            let xe = pose.x + ray.r * ray.dir.0;
            xlo = xlo.min(xe);
            xhi = xhi.max(xe);
        }
        self.ensure(self.cell_of(xlo), self.cell_of(xhi), self.cell_of(pose.x));

        let old_k0 = self.k0;
        let old_flags = self.flags.clone();
        let old_h = self.out_h.clone();

        // Hits: measurement variance from the pose before the scan, then the fusion.
        let slopes: Vec<Option<f64>> = rays
            .iter()
            .map(|ray| {
                ray.hit
                    .then(|| self.local_slope(pose.x + ray.r * ray.dir.0))
                    .flatten()
            })
            .collect();
        let sr2 = noise * noise;
        for (ray, slope) in rays.iter().zip(&slopes) {
            if !ray.hit {
                continue;
            }
            let (xh, zh) = (pose.x + ray.r * ray.dir.0, pose.z + ray.r * ray.dir.1);
            let Some(i) = self.index_of(xh) else { continue };
            let s = slope.unwrap_or(0.0).clamp(-1.0, 1.0);
            let (st, ct) = ray.theta.sin_cos();
            let r = ray.r;
            // Linearized height error e = z_hit - h(x_hit): range along the ray, sensor x and z,
            // and pitch turning the ray (module docs).
            let meas_var = sr2 * (st - s * ct).powi(2)
                + (pose_std.x_m * s).powi(2)
                + pose_std.z_m.powi(2)
                + (pose_std.pitch_rad * r * (ct + s * st)).powi(2)
                + self.cfg.min_height_std_m.powi(2);
            self.fuse(i, zh, meas_var.max(self.cfg.variance_floor_m2));
        }

        // Free space: the ray's lowest height over each cell it crossed before its end cell.
        for ray in &rays {
            self.carve(pose, ray);
        }

        self.classify();
        let flagged = self.flagged_extent();
        self.extent = match (self.extent, flagged) {
            (Some((a, b)), Some((c, d))) => Some((a.min(c), b.max(d))),
            (e, f) => e.or(f),
        };
        self.clip_extent();

        // Compare the published map with what it was before this scan.
        let shift = (old_k0 - self.k0) as isize;
        let mut changed = false;
        for (i, (&f, &h)) in self.flags.iter().zip(&self.out_h).enumerate() {
            let j = i as isize - shift;
            let (of, oh) = if j >= 0 && (j as usize) < old_flags.len() {
                (old_flags[j as usize], old_h[j as usize])
            } else {
                (FLAG_UNKNOWN, f64::NAN)
            };
            if f != of || (f == FLAG_GROUND && (h - oh).abs() > self.cfg.change_threshold_m) {
                changed = true;
                break;
            }
        }
        changed
    }

    /// The perceived extent `(x_min, x_max)`: the x-range of the cells that hold ground or a
    /// gap, over all scans so far. `None` before anything was seen.
    pub fn extent(&self) -> Option<(f64, f64)> {
        self.extent
    }

    /// `(x0, dx, heights, variances)`: the centre of cell 0, the cell size and per cell the
    /// height estimate and its variance; NaN where the cell holds no ground (unknown or a gap,
    /// see [`ElevationMap::flags`]).
    pub fn cells(&self) -> (f64, f64, &[f64], &[f64]) {
        let dx = self.cfg.cell_m;
        let x0 = self.anchor + (self.k0 as f64 + 0.5) * dx;
        (x0, dx, &self.out_h, &self.out_var)
    }

    /// Per cell: [`FLAG_UNKNOWN`], [`FLAG_GROUND`] or [`FLAG_GAP`].
    pub fn flags(&self) -> &[u8] {
        &self.flags
    }

    /// The detected gaps `[x0, x1]` (cell boundaries), sorted.
    pub fn gaps(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        let mut i = 0;
        let n = self.flags.len();
        while i < n {
            if self.flags[i] == FLAG_GAP {
                let a = i;
                while i < n && self.flags[i] == FLAG_GAP {
                    i += 1;
                }
                out.push([self.left_of(a), self.left_of(i)]);
            } else {
                i += 1;
            }
        }
        out
    }

    /// A terrain the planner's models can walk on: the mapped profile (points at cell centres,
    /// vertical faces where neighbouring cells jump by more than
    /// [`MapConfig::step_threshold_m`], simplified within [`MapConfig::simplify_tol_m`]) and the
    /// detected gaps inside the perceived extent; `known`'s profile and gaps before the extent
    /// (a vertical face joins them where the heights differ by more than the step threshold);
    /// beyond it flat ground at the last mapped height, or `known` again with [`Ahead::Known`].
    ///
    /// The result has slope 0 (heights are world heights; `known`'s slope is folded into its
    /// points, exact between them) and no explicit cost. Its profile may span `known`'s whole
    /// range: derive a cost over a window ([`CostCloud::from_terrain_in`]) or use
    /// [`ElevationMap::cost_cloud`]. Without an extent this is `known` itself.
    pub fn to_terrain(&self, known: &Terrain) -> Terrain {
        let right = match self.cfg.ahead {
            Ahead::Flat => None,
            Ahead::Known => Some(known),
        };
        self.build_terrain(Some(known), right)
            .unwrap_or_else(|| known.clone())
    }

    /// The terrain-cost point cloud over the perceived extent, derived from the mapped profile
    /// (flat continuation outside it) by [`CostCloud::from_terrain_in`] with `params`, plus
    /// [`MapConfig::unknown_cost`] on cells never seen. Empty without an extent.
    pub fn cost_cloud(&self, params: &DeriveParams) -> CostCloud {
        let (Some((e0, e1)), Some(terrain)) = (self.extent, self.build_terrain(None, None)) else {
            return CostCloud { points: Vec::new() };
        };
        let mut cloud = CostCloud::from_terrain_in(&terrain, e0, e1, params);
        if self.cfg.unknown_cost > 0.0 {
            for p in &mut cloud.points {
                if let Some(i) = self.index_of(p[0]) {
                    if self.flags[i] == FLAG_UNKNOWN {
                        p[1] += self.cfg.unknown_cost;
                    }
                }
            }
        }
        cloud
    }

    // ---- grid bookkeeping ------------------------------------------------------------------

    fn cell_of(&self, x: f64) -> i64 {
        let k = ((x - self.anchor) / self.cfg.cell_m).floor();
        k.clamp(-9e15, 9e15) as i64
    }

    fn index_of(&self, x: f64) -> Option<usize> {
        if !x.is_finite() {
            return None;
        }
        let i = self.cell_of(x) - self.k0;
        (i >= 0 && (i as usize) < self.mean.len()).then_some(i as usize)
    }

    /// Left boundary of cell index i.
    fn left_of(&self, i: usize) -> f64 {
        self.anchor + (self.k0 + i as i64) as f64 * self.cfg.cell_m
    }

    fn centre_of(&self, i: usize) -> f64 {
        self.anchor + ((self.k0 + i as i64) as f64 + 0.5) * self.cfg.cell_m
    }

    /// Make the grid cover cells klo..=khi, keeping at most `max_cells` cells: the scan's own
    /// range is clipped around the sensor's cell `ks`, then the old cells farthest from it go.
    fn ensure(&mut self, klo: i64, khi: i64, ks: i64) {
        let max = self.cfg.max_cells as i64;
        let (mut klo, mut khi) = (klo.min(ks), khi.max(ks));
        if khi - klo + 1 > max {
            let half = max / 2;
            klo = klo.max(ks - half);
            khi = (klo + max - 1).min(khi);
        }
        if self.mean.is_empty() {
            self.k0 = klo;
        }
        let cur_lo = self.k0;
        let cur_hi = self.k0 + self.mean.len() as i64 - 1;
        let new_lo = cur_lo.min(klo);
        let new_hi = cur_hi.max(khi);
        if new_lo < cur_lo {
            let m = (cur_lo - new_lo) as usize;
            self.prepend(m);
            self.k0 = new_lo;
        }
        if new_hi > cur_hi {
            let m = (new_hi - cur_hi) as usize;
            self.append(m);
        }
        let len = self.mean.len() as i64;
        if len > max {
            let excess = (len - max) as usize;
            // Drop from the side farther from the scan.
            let mid = (klo + khi) / 2;
            if mid - self.k0 > self.k0 + len - 1 - mid {
                self.drop_front(excess);
                self.k0 += excess as i64;
            } else {
                self.drop_back(excess);
            }
        }
    }

    fn prepend(&mut self, m: usize) {
        fn pre<T: Copy>(v: &mut Vec<T>, m: usize, x: T) {
            v.splice(0..0, std::iter::repeat_n(x, m));
        }
        pre(&mut self.mean, m, f64::NAN);
        pre(&mut self.var, m, f64::NAN);
        pre(&mut self.hits, m, 0);
        pre(&mut self.ceiling, m, f64::INFINITY);
        pre(&mut self.flags, m, FLAG_UNKNOWN);
        pre(&mut self.out_h, m, f64::NAN);
        pre(&mut self.out_var, m, f64::NAN);
    }

    fn append(&mut self, m: usize) {
        let n = self.mean.len() + m;
        self.mean.resize(n, f64::NAN);
        self.var.resize(n, f64::NAN);
        self.hits.resize(n, 0);
        self.ceiling.resize(n, f64::INFINITY);
        self.flags.resize(n, FLAG_UNKNOWN);
        self.out_h.resize(n, f64::NAN);
        self.out_var.resize(n, f64::NAN);
    }

    fn drop_front(&mut self, m: usize) {
        self.mean.drain(..m);
        self.var.drain(..m);
        self.hits.drain(..m);
        self.ceiling.drain(..m);
        self.flags.drain(..m);
        self.out_h.drain(..m);
        self.out_var.drain(..m);
    }

    fn drop_back(&mut self, m: usize) {
        let n = self.mean.len() - m;
        self.mean.truncate(n);
        self.var.truncate(n);
        self.hits.truncate(n);
        self.ceiling.truncate(n);
        self.flags.truncate(n);
        self.out_h.truncate(n);
        self.out_var.truncate(n);
    }

    fn clip_extent(&mut self) {
        if let Some((a, b)) = self.extent {
            if self.mean.is_empty() {
                self.extent = None;
                return;
            }
            let lo = self.left_of(0);
            let hi = self.left_of(self.mean.len());
            let (a, b) = (a.max(lo), b.min(hi));
            self.extent = (a <= b).then_some((a, b));
        }
    }

    // ---- evidence ----------------------------------------------------------------------------

    /// Slope of the mapped ground around x from the two neighbouring cells, if both are known.
    fn local_slope(&self, x: f64) -> Option<f64> {
        let i = self.index_of(x)?;
        if i == 0 || i + 1 >= self.mean.len() {
            return None;
        }
        let (a, b) = (self.mean[i - 1], self.mean[i + 1]);
        (a.is_finite() && b.is_finite()).then(|| (b - a) / (2.0 * self.cfg.cell_m))
    }

    /// The per-cell Kalman update with the top-surface rule (module docs).
    fn fuse(&mut self, i: usize, z: f64, r: f64) {
        let floor = self.cfg.variance_floor_m2;
        let (h, p) = (self.mean[i], self.var[i]);
        if !(h.is_finite() && p.is_finite()) {
            self.mean[i] = z;
            self.var[i] = r;
        } else {
            let d = z - h;
            let s = p + r;
            let thr = self.cfg.mahalanobis_threshold;
            if d * d <= thr * thr * s {
                let k = p / s;
                self.mean[i] = h + k * d;
                self.var[i] = ((1.0 - k) * p).max(floor);
            } else if d > 0.0 {
                self.mean[i] = z;
                self.var[i] = r;
            } else {
                self.var[i] = p + self.cfg.multi_height_noise_m2;
            }
        }
        self.hits[i] = self.hits[i].saturating_add(1);
    }

    /// Lower the ceilings of the cells the ray crossed before its end cell (the end cell too when
    /// the ray returned nothing).
    fn carve(&mut self, pose: &SensorPose, ray: &Ray) {
        let (cx, cz) = ray.dir;
        let xe = pose.x + ray.r * cx;
        let ze = pose.z + ray.r * cz;
        let n = self.mean.len();
        let Some(is) = self.index_of(pose.x) else {
            return;
        };
        let (ie, end_in_grid) = match self.index_of(xe) {
            Some(i) => (i, true),
            None if cx >= 0.0 => (n - 1, false),
            None => (0, false),
        };
        let skip_end = ray.hit && end_in_grid;
        let vertical = cx.abs() < 1e-12;
        let z_at = |x: f64| pose.z + (x - pose.x) / cx * cz;
        let (xa, xb) = if pose.x <= xe {
            (pose.x, xe)
        } else {
            (xe, pose.x)
        };
        let (from, to) = if is <= ie { (is, ie) } else { (ie, is) };
        for i in from..=to {
            if skip_end && i == ie {
                continue;
            }
            let zmin = if vertical {
                pose.z.min(ze)
            } else {
                let l = self.left_of(i).max(xa);
                let r = self.left_of(i + 1).min(xb);
                if l > r {
                    continue;
                }
                z_at(l).min(z_at(r))
            };
            if zmin < self.ceiling[i] {
                self.ceiling[i] = zmin;
            }
        }
    }

    // ---- classification ----------------------------------------------------------------------

    /// Recompute the flags and the published heights and variances.
    fn classify(&mut self) {
        let n = self.mean.len();
        let known: Vec<bool> = (0..n).map(|i| self.mean[i].is_finite()).collect();
        let gap1 = self.gap_pass(&known);
        let usable: Vec<bool> = (0..n).map(|i| known[i] && !gap1[i]).collect();
        let mut gap = self.gap_pass(&usable);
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

    /// Cells lying more than `gap_depth_m` below the neighbouring ground on both sides (by their
    /// height when known, else by their ceiling), the ground being the `usable` cells.
    fn gap_pass(&self, usable: &[bool]) -> Vec<bool> {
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
        let d = self.cfg.gap_depth_m;
        (0..n)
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
                let reference = match (l, r) {
                    (Some(a), Some(b)) => a.min(b),
                    (Some(a), None) | (None, Some(a)) => a,
                    (None, None) => return probe == f64::NEG_INFINITY,
                };
                probe < reference - d
            })
            .collect()
    }

    /// Cells [first, last] that hold ground or a gap, as x boundaries.
    fn flagged_extent(&self) -> Option<(f64, f64)> {
        let first = self.flags.iter().position(|&f| f != FLAG_UNKNOWN)?;
        let last = self.flags.iter().rposition(|&f| f != FLAG_UNKNOWN)?;
        Some((self.left_of(first), self.left_of(last + 1)))
    }

    // ---- the profile -------------------------------------------------------------------------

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
    fn build_terrain(&self, left: Option<&Terrain>, right: Option<&Terrain>) -> Option<Terrain> {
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
