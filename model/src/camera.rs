//! The range camera: a fan of rays in the walking plane, cast exactly against a [`Terrain`].
//!
//! The thesis' robot sees the terrain ahead with a depth camera (§1.1, §7.3.1); in the plane this
//! is a fan of `rays` rays spread evenly over the field of view, each returning the distance to
//! the first solid point it meets, with Gaussian range noise.
//!
//! Frames: x forward (walking direction), z up. A ray's angle `a` in the sensor frame is measured
//! from the optical axis, positive up (counter-clockwise). The optical axis is pitched
//! `pose.pitch_rad + cam.pitch_rad` below the horizontal, so the ray points along world angle
//! `θ = a - (pose.pitch_rad + cam.pitch_rad)` from +x (counter-clockwise positive), direction
//! `(cos θ, sin θ)`.
//!
//! What is solid follows [`Terrain`]: the region below the height profile (slope included),
//! with vertical faces where the profile repeats an x, and nothing at all strictly inside a gap.
//! A gap is a bottomless slot: a ray that enters it falls through, and returns only if it meets
//! the gap's far wall (the vertical side of the ground beyond the gap, below its lip) within
//! range.
//!
//! Where the camera is on the robot ([`mount_pose`]) is one function of the full state, so the
//! simulated robot's true pose and the controller's estimate of it (from odometry and its
//! joint-angle estimate) are the same geometry.

use crate::ad::wrap;
use crate::models::{AnyWalker, FullState, ModelKind, Walker};
use crate::terrain::{Ground, Terrain};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// A planar range camera.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    /// Largest range that returns, m; farther hits read as no return.
    pub range_max_m: f64,
    /// Full field of view, rad; the rays span `[-fov/2, +fov/2]` about the optical axis.
    pub fov_rad: f64,
    /// Number of rays, spread evenly over the field of view, both ends included (one ray looks
    /// along the axis).
    pub rays: usize,
    /// Optical axis below the horizontal, looking ahead (+x), rad.
    pub pitch_rad: f64,
    /// Standard deviation of the Gaussian range noise, m (0 = exact ranges).
    pub noise_std_m: f64,
    /// Scan rate, Hz (used by whoever runs the camera; the cast itself has no time).
    pub rate_hz: f64,
}

impl Default for Camera {
    /// A forward-down-looking camera for a walker whose camera sits about 1 m above the ground:
    /// the axis 0.72 rad (41°) down and a 0.8 rad (46°) field of view see the ground from about
    /// 0.48 m to 3.0 m ahead; 3.5 m range, 240 rays (about 1 cm apart at 2 m), 5 mm noise, 30 Hz.
    fn default() -> Self {
        Camera {
            range_max_m: 3.5,
            fov_rad: 0.8,
            rays: 240,
            pitch_rad: 0.72,
            noise_std_m: 0.005,
            rate_hz: 30.0,
        }
    }
}

impl Camera {
    /// The ray angles in the sensor frame, ascending from `-fov/2` (the lowest ray) to `+fov/2`.
    pub fn angles(&self) -> Vec<f64> {
        let n = self.rays;
        match n {
            0 => Vec::new(),
            1 => vec![0.0],
            _ => (0..n)
                .map(|i| -0.5 * self.fov_rad + self.fov_rad * i as f64 / (n - 1) as f64)
                .collect(),
        }
    }
}

/// Where the camera is when it takes a scan.
///
/// `pitch_rad` is the pitch of the body the camera is fixed to, positive nose-down (the same
/// sense as [`Camera::pitch_rad`]); for a body whose absolute angle φ is measured from the
/// vertical, positive leaning back, `pitch_rad = -φ` (taking φ = 0 as the mount's reference).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SensorPose {
    /// Camera position, m.
    pub x: f64,
    pub z: f64,
    /// Body pitch, positive nose-down, rad.
    pub pitch_rad: f64,
}

/// Height of the 5-link's camera above the hip along the torso, m. Table 7.2 gives the torso's
/// centre of mass 0.085 m above the hip but no length; the camera sits at twice that.
pub const FIVE_LINK_CAMERA_HEIGHT_M: f64 = 0.17;

/// Where the range camera is for the full state `q` of `walker` (its base the stance foot): on
/// the 5-link at the top of the torso and turning with it; on the NIP and the CGW at the hip,
/// turning with the bisector of the two legs (the body they carry). The pitch is that body's,
/// positive nose-down: `pitch_rad = -φ_body`, with φ_body its absolute angle from the vertical in
/// the model's convention (positive leaning back).
///
/// The simulated robot calls it with the true state; the controller with its estimate (the
/// odometry's stance foot and the filter's angles), so the two differ only by the estimate.
///
/// ```
/// use footfall_model::camera::{mount_pose, FIVE_LINK_CAMERA_HEIGHT_M};
/// use footfall_model::gait::starting_gait;
/// use footfall_model::models::{FullState, Walker};
/// use footfall_model::poincare::Settings;
/// use footfall_model::ModelKind;
///
/// let (w, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
/// let mut q = FullState::<f64>::zeros(w.chain().dof());
/// w.unproject(&gait.x, &mut q).unwrap();
/// let pose = mount_pose(&w, &q);
/// let hip = w.chain().joint(q.base, &q.phi[..q.n], w.hip_joint());
/// let d = (pose.x - hip[0]).hypot(pose.z - hip[1]);
/// assert!((d - FIVE_LINK_CAMERA_HEIGHT_M).abs() < 1e-12);
/// assert_eq!(pose.pitch_rad, -q.phi[2]);
/// ```
pub fn mount_pose(walker: &AnyWalker, q: &FullState<f64>) -> SensorPose {
    let hip = walker
        .chain()
        .joint(q.base, &q.phi[..q.n], walker.hip_joint());
    let (position, angle) = match walker {
        AnyWalker::FiveLink(_) => {
            let torso = q.phi[2];
            let e = [-torso.sin(), torso.cos()];
            (
                [
                    hip[0] + FIVE_LINK_CAMERA_HEIGHT_M * e[0],
                    hip[1] + FIVE_LINK_CAMERA_HEIGHT_M * e[1],
                ],
                torso,
            )
        }
        w => {
            debug_assert!(matches!(w.kind(), ModelKind::Cgw | ModelKind::Nip));
            // the stance leg points up along φ_0, the swing leg up along φ_1 + π
            let up_swing = q.phi[1] + std::f64::consts::PI;
            (hip, wrap(q.phi[0] + 0.5 * wrap(up_swing - q.phi[0])))
        }
    };
    SensorPose {
        x: position[0],
        z: position[1],
        pitch_rad: -angle,
    }
}

/// One range scan.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Scan {
    /// Ray angles in the sensor frame, rad (see the module docs).
    pub angles: Vec<f64>,
    /// Measured ranges, m; `f64::INFINITY` where the ray returned nothing.
    pub ranges: Vec<f64>,
}

/// World direction `(cos θ, sin θ)` of the ray with sensor-frame angle `a`.
pub fn ray_direction(pose: &SensorPose, cam: &Camera, a: f64) -> (f64, f64) {
    let theta = a - (pose.pitch_rad + cam.pitch_rad);
    (theta.cos(), theta.sin())
}

/// Cast every ray of `cam` from `pose` against `terrain`.
///
/// Ranges are exact ray–terrain intersections ([`intersect`]) plus N(0, noise_std_m²) noise
/// (clamped at 0); a true range beyond `range_max_m` is no return (`f64::INFINITY`), whatever
/// the noise. A noise standard deviation that is not positive and finite means no noise (and no
/// random numbers drawn). The noise is drawn once per returning ray, in ray order, so a given
/// RNG state gives the same scan.
pub fn cast(terrain: &Terrain, pose: &SensorPose, cam: &Camera, rng: &mut impl Rng) -> Scan {
    let angles = cam.angles();
    let noise = (cam.noise_std_m.is_finite() && cam.noise_std_m > 0.0)
        .then(|| Normal::new(0.0, cam.noise_std_m).ok())
        .flatten();
    let ranges = angles
        .iter()
        .map(|&a| {
            let dir = ray_direction(pose, cam, a);
            match intersect(terrain, [pose.x, pose.z], dir, cam.range_max_m) {
                Some(r) => match &noise {
                    Some(n) => (r + n.sample(rng)).max(0.0),
                    None => r,
                },
                None => f64::INFINITY,
            }
        })
        .collect();
    Scan { angles, ranges }
}

/// Distance along the ray from `origin` in the unit direction `dir` to the first solid point of
/// `terrain`, if it is at most `range_max`.
///
/// Exact for the polyline (with the slope term, which keeps segments straight), its vertical
/// faces, its horizontal continuation beyond the ends, and the walls of gaps. An origin inside
/// the solid (below the ground) or non-finite input returns `None`.
pub fn intersect(
    terrain: &Terrain,
    origin: [f64; 2],
    dir: (f64, f64),
    range_max: f64,
) -> Option<f64> {
    let [px, pz] = origin;
    let (cx, cz) = dir;
    if !(px.is_finite() && pz.is_finite() && cx.is_finite() && cz.is_finite()) {
        return None;
    }
    if range_max.is_nan() || range_max < 0.0 {
        return None;
    }
    let range_max = range_max.min(1e9);
    let norm = cx.hypot(cz);
    if norm == 0.0 {
        return None;
    }
    let (cx, cz) = (cx / norm, cz / norm);

    // A (nearly) vertical ray only sees the ground straight below or above it.
    if cx.abs() < 1e-12 {
        return match terrain.ground(px) {
            Ground::Gap { .. } => None,
            Ground::Solid { z, .. } => {
                if pz < z {
                    None
                } else if cz < 0.0 {
                    let t = (pz - z) / -cz;
                    (t <= range_max).then_some(t)
                } else {
                    (pz == z).then_some(0.0)
                }
            }
        };
    }

    let x_end = px + range_max * cx;
    let (lo, hi) = if cx > 0.0 { (px, x_end) } else { (x_end, px) };
    // Breakpoints strictly inside the ray's x-range: profile vertices and gap ends. Between two
    // consecutive breakpoints the ground is one straight line (or absent, in a gap).
    let mut breaks: Vec<f64> = Vec::new();
    let p = &terrain.profile;
    let a = p.partition_point(|q| q[0] <= lo);
    let b = p.partition_point(|q| q[0] < hi);
    breaks.extend(p[a..b.max(a)].iter().map(|q| q[0]));
    for g in &terrain.gaps {
        for &e in g {
            if e > lo && e < hi {
                breaks.push(e);
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    if cx < 0.0 {
        breaks.reverse();
    }

    let t_of = |x: f64| (x - px) / cx;
    let mut u = px; // start of the current piece, along the ray
    let ends = breaks.iter().copied().chain(std::iter::once(x_end));
    for (k, v) in ends.enumerate() {
        let m = 0.5 * (u + v);
        if let Some((h0, s)) = ground_line(terrain, m) {
            let line = |x: f64| h0 + s * (x - m);
            let (tu, tv) = if k == 0 {
                (0.0, t_of(v))
            } else {
                (t_of(u), t_of(v))
            };
            let tv = if v == x_end { range_max } else { tv };
            let gu = pz + tu * cz - line(u);
            let gv = pz + tv * cz - line(v);
            if gu < 0.0 {
                // At the sensor: it is inside the solid. Elsewhere: the ray meets a vertical
                // face or a gap's far wall at the boundary u.
                return if k == 0 { None } else { Some(tu) };
            }
            if gv < 0.0 || (gv == 0.0 && gu > 0.0) {
                let t = tu + (tv - tu) * gu / (gu - gv);
                return (t <= range_max).then_some(t.clamp(tu, tv));
            }
        }
        u = v;
    }
    None
}

/// The ground line around x (strictly inside one piece): `(height(x), dz/dx)`, or `None` in a
/// gap.
fn ground_line(terrain: &Terrain, x: f64) -> Option<(f64, f64)> {
    match terrain.ground(x) {
        Ground::Gap { .. } => None,
        Ground::Solid { z, dzdx } => Some((z, dzdx)),
    }
}
