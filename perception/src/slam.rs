//! EKF SLAM: the sensor's planar pose and terrain landmarks from range scans and odometry
//! (thesis 1.1, 7.3.1, Fig 7.7: the terrain map is "built using an EKF SLAM algorithm", and
//! Fig 7.8 plans over it).
//!
//! The robot reports each scan with its *odometry* pose: leg kinematics chained from stance
//! foot to stance foot and the IMU's pitch. Foot slip and encoder bias make that pose drift
//! with the distance walked. The filter's state is
//!
//! μ = [x, z, ψ, β, l₁ₓ, l₁𝓏, …, l_Lₓ, l_L𝓏]
//!
//! the camera position and body pitch ψ (positive nose-down, as [`SensorPose`]) in the SLAM
//! frame (the odometry frame at the first scan), the odometry's scale error β along x (foot
//! slip with a mean makes every step's kinematic length too long by the same fraction), and up
//! to [`SlamConfig::max_landmarks`] point landmarks ([`features`]: corners and occluding
//! edges of the terrain).
//!
//! - **Prediction** from the odometry increment Δ between consecutive scans: x += (1 + β) Δx,
//!   z += Δz, ψ += Δψ, β ← a β with a = exp(−|Δ| / [`SlamConfig::scale_correlation_m`]);
//!   F = I but ∂x/∂β = Δx and ∂β/∂β = a; Q adds [`SlamConfig::odometry_std_per_m`] per
//!   metre moved (and [`SlamConfig::odometry_min_std_m`] per scan) to x and z,
//!   [`SlamConfig::pitch_std_rad`] to ψ and (1 − a²) σ_β² to β.
//! - **Measurement** of landmark l in the body frame: h = R(ψ) (l − s), s = (x, z),
//!   R(ψ) = [[cos ψ, −sin ψ], [sin ψ, cos ψ]] ([`observation`], its Jacobian checked against
//!   finite differences in the tests); R the feature's covariance from its line fits.
//! - **Association**: each feature to the nearest landmark by Mahalanobis distance νᵀS⁻¹ν,
//!   accepted below [`SlamConfig::gate_chi2`], and only when no second landmark is also inside
//!   the gate (regularly spaced, identical boxes give look-alike corners: an ambiguous feature is
//!   skipped, never guessed). A landmark takes at most one feature per scan.
//! - **Landmarks** start from features farther than [`SlamConfig::new_landmark_chi2`] from every
//!   landmark, after the scan's matched features have corrected the pose (the new landmark's
//!   covariance and cross-covariance from the corrected pose and the feature). Past
//!   [`SlamConfig::max_landmarks`] the landmark seen longest ago is marginalized: its rows and
//!   columns are dropped, which is exact for a Gaussian.
//! - **Bad scans**: a NaN or negative range or a non-finite pose rejects the scan; an odometry
//!   increment longer than [`SlamConfig::max_odometry_jump_m`] (a pose that is not a step from
//!   the last) rejects it and leaves the estimate where it was; after
//!   [`SlamConfig::reanchor_after`] such scans in a row that agree with each other, the odometry
//!   is taken to have been reset and the filter goes on from it (the jump ignored). A scan with
//!   no returns or no features only predicts.
//!
//! The map is built from the corrected poses (the perception node integrates each scan with
//! [`Slam::pose`] after the update); cells already fused are not moved when a later correction
//! moves the pose.

pub mod features;

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use crate::camera::{Camera, Scan, SensorPose};
use crate::map::PoseStd;
pub use features::{extract, Feature, FeatureConfig, FeatureKind};

/// Entries of the state before the landmarks: x, z, ψ, β.
pub const POSE_DIM: usize = 4;
const X: usize = 0;
const Z: usize = 1;
const PSI: usize = 2;
const BETA: usize = 3;

/// The filter's settings (perception's config, `slam` section).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlamConfig {
    /// Most landmarks in the state.
    pub max_landmarks: usize,
    /// A feature is associated with a landmark within this Mahalanobis distance² (χ², 2
    /// degrees of freedom: 9.21 is 99 %).
    pub gate_chi2: f64,
    /// A feature farther than this (Mahalanobis²) from every landmark starts a new one; between
    /// the gate and this it is dropped.
    pub new_landmark_chi2: f64,
    /// Odometry noise along x and z per metre of the increment (standard deviation), m/m.
    pub odometry_std_per_m: f64,
    /// Odometry noise per scan however short the increment, m.
    pub odometry_min_std_m: f64,
    /// Pitch noise per scan, rad.
    pub pitch_std_rad: f64,
    /// Standard deviation of the odometry's scale error β (prior and steady state).
    pub scale_prior_std: f64,
    /// β is the scale error of the recent odometry: a first-order Gauss–Markov process that
    /// forgets over this distance walked, m. As a constant, β would tie the whole distance
    /// walked to every estimate of it: a β learnt from the first landmarks after 4 m of flat
    /// ground, biased by a few millimetres of feature error across a few scans, moved the
    /// estimate by centimetres, landmarks and all.
    pub scale_correlation_m: f64,
    /// Standard deviation of the first pose along x and z, m, and in pitch, rad.
    pub start_std_m: f64,
    pub start_pitch_std_rad: f64,
    /// An odometry increment longer than this between two scans is a jump, m.
    pub max_odometry_jump_m: f64,
    /// After this many jump scans in a row that agree with each other, go on from them.
    pub reanchor_after: usize,
    /// Each feature's covariance is scaled by this (> 1 allows for what the line fits do not
    /// see: a corner's rounding, the errors of consecutive scans of one edge moving together).
    pub feature_cov_scale: f64,
    pub features: FeatureConfig,
}

impl Default for SlamConfig {
    fn default() -> Self {
        SlamConfig {
            max_landmarks: 30,
            gate_chi2: 9.21,
            new_landmark_chi2: 60.0,
            odometry_std_per_m: 0.01,
            odometry_min_std_m: 2e-4,
            pitch_std_rad: 1e-4,
            scale_prior_std: 0.02,
            scale_correlation_m: 2.0,
            start_std_m: 1e-3,
            start_pitch_std_rad: 1e-3,
            max_odometry_jump_m: 0.5,
            reanchor_after: 3,
            feature_cov_scale: 6.0,
            features: FeatureConfig::default(),
        }
    }
}

/// Why a scan did not update the filter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, thiserror::Error)]
pub enum ScanRejection {
    #[error("range {index} is {value} (NaN or negative): the scan is dropped")]
    BadRange { index: usize, value: f64 },
    #[error("the scan's odometry pose is not finite")]
    BadPose,
    #[error("{angles} angles for {ranges} ranges")]
    Length { angles: usize, ranges: usize },
    #[error(
        "the odometry moved {distance_m:.3} m since the last scan (limit {limit_m} m): the scan is dropped"
    )]
    OdometryJump { distance_m: f64, limit_m: f64 },
}

/// What one scan did to the filter.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScanOutcome {
    /// `None`: the scan predicted (and corrected, when it matched landmarks).
    pub rejected: Option<ScanRejection>,
    /// The odometry was taken to have been reset and the filter went on from it.
    pub reanchored: bool,
    /// Features extracted.
    pub features: usize,
    /// (landmark id, feature index) of each feature that corrected the pose.
    pub matched: Vec<(u64, usize)>,
    /// (landmark id, feature index) of each landmark started from this scan.
    pub started: Vec<(u64, usize)>,
    /// Features within the gate of two landmarks, skipped.
    pub ambiguous: usize,
    /// Features outside the gate but too near a landmark to start one, dropped.
    pub dropped: usize,
    /// Landmarks marginalized to make room.
    pub marginalized: usize,
}

impl ScanOutcome {
    fn rejected(r: ScanRejection) -> ScanOutcome {
        ScanOutcome {
            rejected: Some(r),
            reanchored: false,
            features: 0,
            matched: Vec::new(),
            started: Vec::new(),
            ambiguous: 0,
            dropped: 0,
            marginalized: 0,
        }
    }
}

/// A landmark as the filter holds it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Landmark {
    pub id: u64,
    pub kind: FeatureKind,
    /// Position in the SLAM frame, m.
    pub x: f64,
    pub z: f64,
    /// Its covariance (row-major 2 × 2), m².
    pub cov: [f64; 4],
    /// Scans that matched it.
    pub seen: u64,
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    id: u64,
    kind: FeatureKind,
    last_seen: u64,
    seen: u64,
}

/// The filter. Its frame is the odometry's at the first scan.
#[derive(Debug, Clone)]
pub struct Slam {
    cfg: SlamConfig,
    mu: DVector<f64>,
    p: DMatrix<f64>,
    slots: Vec<Slot>,
    next_id: u64,
    /// The odometry pose of the last scan the filter took, and of the jump scans after it.
    odom_ref: Option<SensorPose>,
    jumps: Vec<SensorPose>,
    scans: u64,
}

/// A landmark's predicted body-frame position h and its Jacobians (rows: h's x and z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    pub h: [f64; 2],
    /// ∂h/∂s.
    pub ds: [[f64; 2]; 2],
    /// ∂h/∂ψ.
    pub dpsi: [f64; 2],
    /// ∂h/∂l.
    pub dl: [[f64; 2]; 2],
}

/// A feature's innovation against a landmark.
struct Innovation {
    d2: f64,
    nu: Vector2<f64>,
    s: Matrix2<f64>,
    hm: DMatrix<f64>,
}

/// The predicted body-frame position of landmark `l` from sensor position `s` and pitch `psi`,
/// h = R(ψ) (l − s), with its Jacobians.
pub fn observation(s: [f64; 2], psi: f64, l: [f64; 2]) -> Observation {
    let (sn, c) = psi.sin_cos();
    let d = [l[0] - s[0], l[1] - s[1]];
    let h = [c * d[0] - sn * d[1], sn * d[0] + c * d[1]];
    let r = [[c, -sn], [sn, c]];
    let dpsi = [-sn * d[0] - c * d[1], c * d[0] - sn * d[1]];
    Observation {
        h,
        ds: [[-c, sn], [-sn, -c]],
        dpsi,
        dl: r,
    }
}

impl Slam {
    pub fn new(cfg: SlamConfig) -> Slam {
        Slam {
            cfg,
            mu: DVector::zeros(POSE_DIM),
            p: DMatrix::zeros(POSE_DIM, POSE_DIM),
            slots: Vec::new(),
            next_id: 0,
            odom_ref: None,
            jumps: Vec::new(),
            scans: 0,
        }
    }

    pub fn config(&self) -> &SlamConfig {
        &self.cfg
    }

    /// Whether a scan has started the filter.
    pub fn started(&self) -> bool {
        self.odom_ref.is_some()
    }

    /// The camera's pose in the SLAM frame.
    pub fn pose(&self) -> SensorPose {
        SensorPose {
            x: self.mu[X],
            z: self.mu[Z],
            pitch_rad: self.mu[PSI],
        }
    }

    /// Covariance of (x, z, ψ), row-major 3 × 3.
    pub fn pose_covariance(&self) -> [f64; 9] {
        let mut c = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                c[3 * i + j] = self.p[(i, j)];
            }
        }
        c
    }

    /// The pose's standard deviations, for placing a scan in the map.
    pub fn pose_std(&self) -> PoseStd {
        PoseStd {
            x_m: self.p[(X, X)].max(0.0).sqrt(),
            z_m: self.p[(Z, Z)].max(0.0).sqrt(),
            pitch_rad: self.p[(PSI, PSI)].max(0.0).sqrt(),
        }
    }

    /// The odometry's estimated scale error β and its variance.
    pub fn scale_error(&self) -> (f64, f64) {
        (self.mu[BETA], self.p[(BETA, BETA)])
    }

    /// The odometry pose of the last scan the filter took: the one [`Slam::pose`] corrects.
    pub fn odometry(&self) -> Option<SensorPose> {
        self.odom_ref
    }

    /// SLAM minus odometry at the last scan taken: what to add to an odometry position to have
    /// it in the SLAM frame (x, z), m.
    pub fn correction(&self) -> Option<[f64; 2]> {
        self.odom_ref.map(|o| [self.mu[X] - o.x, self.mu[Z] - o.z])
    }

    pub fn landmarks(&self) -> Vec<Landmark> {
        self.slots
            .iter()
            .enumerate()
            .map(|(j, s)| {
                let i = POSE_DIM + 2 * j;
                Landmark {
                    id: s.id,
                    kind: s.kind,
                    x: self.mu[i],
                    z: self.mu[i + 1],
                    cov: [
                        self.p[(i, i)],
                        self.p[(i, i + 1)],
                        self.p[(i + 1, i)],
                        self.p[(i + 1, i + 1)],
                    ],
                    seen: s.seen,
                }
            })
            .collect()
    }

    /// Whether every entry of the state and covariance is finite.
    pub fn is_finite(&self) -> bool {
        self.mu.iter().all(|v| v.is_finite()) && self.p.iter().all(|v| v.is_finite())
    }

    /// Take one scan reported at `odometry` with `cam`: predict, extract features, associate,
    /// correct, start landmarks. A rejected scan leaves the filter as it was.
    pub fn update(&mut self, scan: &Scan, odometry: &SensorPose, cam: &Camera) -> ScanOutcome {
        if scan.angles.len() != scan.ranges.len() {
            return ScanOutcome::rejected(ScanRejection::Length {
                angles: scan.angles.len(),
                ranges: scan.ranges.len(),
            });
        }
        if let Some((index, &value)) = scan
            .ranges
            .iter()
            .enumerate()
            .find(|(_, r)| r.is_nan() || **r < 0.0)
        {
            return ScanOutcome::rejected(ScanRejection::BadRange { index, value });
        }
        if !(odometry.x.is_finite() && odometry.z.is_finite() && odometry.pitch_rad.is_finite()) {
            return ScanOutcome::rejected(ScanRejection::BadPose);
        }
        let mut reanchored = false;
        match self.odom_ref {
            None => self.start(odometry),
            Some(r) => {
                let dist = (odometry.x - r.x).hypot(odometry.z - r.z);
                if dist > self.cfg.max_odometry_jump_m {
                    if !self.take_jump(odometry) {
                        return ScanOutcome::rejected(ScanRejection::OdometryJump {
                            distance_m: dist,
                            limit_m: self.cfg.max_odometry_jump_m,
                        });
                    }
                    reanchored = true;
                } else {
                    self.jumps.clear();
                    self.predict(&r, odometry);
                }
            }
        }
        self.odom_ref = Some(*odometry);
        self.scans += 1;
        let feats = extract(
            &scan.angles,
            &scan.ranges,
            cam.pitch_rad,
            cam.range_max_m,
            &self.cfg.features,
        );
        let mut out = ScanOutcome {
            rejected: None,
            reanchored,
            features: feats.len(),
            matched: Vec::new(),
            started: Vec::new(),
            ambiguous: 0,
            dropped: 0,
            marginalized: 0,
        };
        self.correct_and_map(&feats, &mut out);
        out
    }

    fn start(&mut self, odometry: &SensorPose) {
        let c = &self.cfg;
        self.mu = DVector::from_vec(vec![odometry.x, odometry.z, odometry.pitch_rad, 0.0]);
        self.p = DMatrix::from_diagonal(&DVector::from_vec(vec![
            c.start_std_m.powi(2),
            c.start_std_m.powi(2),
            c.start_pitch_std_rad.powi(2),
            c.scale_prior_std.powi(2),
        ]));
        self.slots.clear();
    }

    /// A jump scan: true when the jumps in a row now agree and the filter goes on from them.
    fn take_jump(&mut self, odometry: &SensorPose) -> bool {
        let agrees = self.jumps.last().is_none_or(|l| {
            (odometry.x - l.x).hypot(odometry.z - l.z) <= self.cfg.max_odometry_jump_m
        });
        if !agrees {
            self.jumps.clear();
        }
        self.jumps.push(*odometry);
        if self.jumps.len() > self.cfg.reanchor_after {
            self.jumps.clear();
            return true; // the estimate stays; the next increment counts from here
        }
        false
    }

    /// The odometry increment from `from` to `to` (module docs).
    fn predict(&mut self, from: &SensorPose, to: &SensorPose) {
        let (dx, dz, dpsi) = (to.x - from.x, to.z - from.z, to.pitch_rad - from.pitch_rad);
        let c = self.cfg;
        let moved = dx.hypot(dz);
        let a = if c.scale_correlation_m > 0.0 {
            (-moved / c.scale_correlation_m).exp()
        } else {
            1.0
        };
        let beta = self.mu[BETA];
        self.mu[X] += (1.0 + beta) * dx;
        self.mu[Z] += dz;
        self.mu[PSI] += dpsi;
        self.mu[BETA] = a * beta;
        // P ← F P Fᵀ, F = I but F[x, β] = dx, F[β, β] = a: rows, then columns
        let n = self.mu.len();
        for j in 0..n {
            let v = self.p[(BETA, j)];
            self.p[(X, j)] += dx * v;
            self.p[(BETA, j)] = a * v;
        }
        for i in 0..n {
            let v = self.p[(i, BETA)];
            self.p[(i, X)] += dx * v;
            self.p[(i, BETA)] = a * v;
        }
        let var_xz = (c.odometry_std_per_m * moved).powi(2) + c.odometry_min_std_m.powi(2);
        self.p[(X, X)] += var_xz;
        self.p[(Z, Z)] += var_xz;
        self.p[(PSI, PSI)] += c.pitch_std_rad.powi(2);
        self.p[(BETA, BETA)] += (1.0 - a * a) * c.scale_prior_std.powi(2);
    }

    fn state_h(&self, j: usize) -> ([f64; 2], DMatrix<f64>) {
        let i = POSE_DIM + 2 * j;
        let Observation { h, ds, dpsi, dl } = observation(
            [self.mu[X], self.mu[Z]],
            self.mu[PSI],
            [self.mu[i], self.mu[i + 1]],
        );
        let mut hm = DMatrix::zeros(2, self.mu.len());
        for r in 0..2 {
            hm[(r, X)] = ds[r][0];
            hm[(r, Z)] = ds[r][1];
            hm[(r, PSI)] = dpsi[r];
            hm[(r, i)] = dl[r][0];
            hm[(r, i + 1)] = dl[r][1];
        }
        (h, hm)
    }

    fn feature_cov(&self, f: &Feature) -> Matrix2<f64> {
        Matrix2::new(f.cov[0], f.cov[1], f.cov[2], f.cov[3]) * self.cfg.feature_cov_scale
    }

    /// Mahalanobis² of feature `f` from landmark `j`, with the innovation and its covariance.
    fn distance(&self, j: usize, f: &Feature) -> Option<Innovation> {
        let (h, hm) = self.state_h(j);
        let s_dyn = &hm * &self.p * hm.transpose();
        let s = Matrix2::new(s_dyn[(0, 0)], s_dyn[(0, 1)], s_dyn[(1, 0)], s_dyn[(1, 1)])
            + self.feature_cov(f);
        let nu = Vector2::new(f.m[0] - h[0], f.m[1] - h[1]);
        let si = s.try_inverse()?;
        let d2 = (nu.transpose() * si * nu)[(0, 0)];
        d2.is_finite().then_some(Innovation { d2, nu, s, hm })
    }

    /// The EKF update with feature innovation `nu` (covariance `s`) of the landmark whose
    /// measurement Jacobian is `hm`.
    fn correct(&mut self, nu: Vector2<f64>, s: Matrix2<f64>, hm: &DMatrix<f64>) {
        let Some(si) = s.try_inverse() else {
            return;
        };
        let pht = &self.p * hm.transpose(); // n × 2
        let si_dyn =
            DMatrix::from_row_slice(2, 2, &[si[(0, 0)], si[(0, 1)], si[(1, 0)], si[(1, 1)]]);
        let k = &pht * &si_dyn; // n × 2
        let nu_dyn = DVector::from_vec(vec![nu[0], nu[1]]);
        self.mu += &k * nu_dyn;
        // P ← P − K S Kᵀ = P − K (P Hᵀ)ᵀ
        self.p -= &k * pht.transpose();
        let pt = self.p.transpose();
        self.p = (&self.p + pt) * 0.5;
    }

    fn correct_and_map(&mut self, feats: &[Feature], out: &mut ScanOutcome) {
        let mut used = vec![false; self.slots.len()];
        let mut unmatched = Vec::new();
        for (fi, f) in feats.iter().enumerate() {
            let mut best: Option<(usize, Innovation)> = None;
            let mut second = f64::INFINITY;
            for (j, _) in used.iter().enumerate().filter(|(_, u)| !**u) {
                let Some(inn) = self.distance(j, f) else {
                    continue;
                };
                match &best {
                    Some((_, b)) if inn.d2 >= b.d2 => second = second.min(inn.d2),
                    _ => {
                        if let Some((_, b)) = &best {
                            second = second.min(b.d2);
                        }
                        best = Some((j, inn));
                    }
                }
            }
            match best {
                Some((_, b)) if b.d2 < self.cfg.gate_chi2 && second < self.cfg.gate_chi2 => {
                    out.ambiguous += 1
                }
                Some((j, b)) if b.d2 < self.cfg.gate_chi2 => {
                    self.correct(b.nu, b.s, &b.hm);
                    used[j] = true;
                    let slot = &mut self.slots[j];
                    slot.last_seen = self.scans;
                    slot.seen += 1;
                    out.matched.push((slot.id, fi));
                }
                _ => unmatched.push(fi),
            }
        }
        for fi in unmatched {
            let f = &feats[fi];
            let far = (0..self.slots.len()).all(|j| {
                self.distance(j, f)
                    .is_none_or(|i| i.d2 > self.cfg.new_landmark_chi2)
            });
            if !far {
                out.dropped += 1;
                continue;
            }
            if self.cfg.max_landmarks == 0 {
                continue;
            }
            if self.slots.len() >= self.cfg.max_landmarks {
                self.marginalize_oldest();
                out.marginalized += 1;
            }
            out.started.push((self.next_id, fi));
            self.add_landmark(f);
        }
    }

    /// Append the landmark of feature `f` seen from the current pose (module docs).
    fn add_landmark(&mut self, f: &Feature) {
        let (sn, c) = self.mu[PSI].sin_cos();
        // l = s + R(ψ)ᵀ m
        let rt = Matrix2::new(c, sn, -sn, c);
        let m = Vector2::new(f.m[0], f.m[1]);
        let l = Vector2::new(self.mu[X], self.mu[Z]) + rt * m;
        let drt = Matrix2::new(-sn, c, -c, -sn); // ∂Rᵀ/∂ψ
        let dpsi = drt * m;
        let n = self.mu.len();
        // G over the pose block: [I₂ | ∂l/∂ψ | 0]
        let mut g = DMatrix::zeros(2, n);
        g[(0, X)] = 1.0;
        g[(1, Z)] = 1.0;
        g[(0, PSI)] = dpsi[0];
        g[(1, PSI)] = dpsi[1];
        let gp = &g * &self.p; // 2 × n: cross-covariance with the state
        let pll_pose = &gp * g.transpose();
        let pll = Matrix2::new(
            pll_pose[(0, 0)],
            pll_pose[(0, 1)],
            pll_pose[(1, 0)],
            pll_pose[(1, 1)],
        ) + rt * self.feature_cov(f) * rt.transpose();
        let mut mu = DVector::zeros(n + 2);
        mu.rows_mut(0, n).copy_from(&self.mu);
        mu[n] = l[0];
        mu[n + 1] = l[1];
        let mut p = DMatrix::zeros(n + 2, n + 2);
        p.view_mut((0, 0), (n, n)).copy_from(&self.p);
        p.view_mut((n, 0), (2, n)).copy_from(&gp);
        p.view_mut((0, n), (n, 2)).copy_from(&gp.transpose());
        for r in 0..2 {
            for cc in 0..2 {
                p[(n + r, n + cc)] = pll[(r, cc)];
            }
        }
        self.mu = mu;
        self.p = p;
        self.slots.push(Slot {
            id: self.next_id,
            kind: f.kind,
            last_seen: self.scans,
            seen: 1,
        });
        self.next_id += 1;
    }

    /// Drop the landmark seen longest ago (the lowest id among equals).
    fn marginalize_oldest(&mut self) {
        let Some(j) =
            (0..self.slots.len()).min_by_key(|&j| (self.slots[j].last_seen, self.slots[j].id))
        else {
            return;
        };
        let i = POSE_DIM + 2 * j;
        self.mu = std::mem::take(&mut self.mu).remove_rows(i, 2);
        self.p = std::mem::take(&mut self.p)
            .remove_rows(i, 2)
            .remove_columns(i, 2);
        self.slots.remove(j);
    }
}
