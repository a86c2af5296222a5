//! A walker drawn as a stick figure: its links as segments in the world for a stance-foot
//! position and absolute link angles (what `footfall report`, `footfall plan --plot` and
//! `footfall gap --plot` draw at each touchdown, after the thesis' Fig 7.4 and 7.8).
//!
//! The points are the chain's joints (3.1.1): link k runs from joint k to joint k + 1 along
//! e(φ_k) = [-sin φ_k, cos φ_k]. The 5-link's torso has no length in its DH row (a = 0, Table
//! 7.2): it is drawn from the hip to the top of the torso where the camera sits
//! ([`FIVE_LINK_CAMERA_HEIGHT_M`]).

use crate::camera::FIVE_LINK_CAMERA_HEIGHT_M;
use crate::models::{FullState, Walker};
use crate::{check_finite, AnyWalker, ModelError, ModelKind};

/// A walker's pose as line segments in the world (x forward, z up, metres).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StickFigure {
    /// One [from, to] per drawn link, stance foot first (the NIP's and CGW's two legs; the
    /// 5-link's stance calf, stance thigh, torso, swing thigh, swing calf).
    pub segments: Vec<[[f64; 2]; 2]>,
    pub stance_foot: [f64; 2],
    /// The distal end of the last link.
    pub swing_foot: [f64; 2],
    pub hip: [f64; 2],
}

/// The stick figure of `walker` with its stance foot at `base` and absolute link angles `phi`
/// (one per link of its chain, from the world vertical, positive leaning back). Errors on a
/// wrong number of angles or a non-finite value (a recording from another model, or garbage).
///
/// ```
/// use footfall_model::figure::stick_figure;
/// use footfall_model::{AnyWalker, ModelKind, Terrain};
///
/// let w = AnyWalker::new(ModelKind::Cgw, Terrain::flat()).unwrap();
/// // legs of 1 m, 30° either side of the vertical: the swing foot lands 1 m ahead
/// let (a, pi) = (30f64.to_radians(), std::f64::consts::PI);
/// let f = stick_figure(&w, [2.0, 0.0], &[-a, pi + a]).unwrap();
/// assert!((f.swing_foot[0] - 3.0).abs() < 1e-12 && f.swing_foot[1].abs() < 1e-12);
/// assert!((f.hip[0] - 2.5).abs() < 1e-12);
/// assert_eq!(f.segments.len(), 2);
/// ```
pub fn stick_figure(
    walker: &AnyWalker,
    base: [f64; 2],
    phi: &[f64],
) -> Result<StickFigure, ModelError> {
    let chain = walker.chain();
    let n = chain.dof();
    if phi.len() != n {
        return Err(ModelError::Dimension {
            what: "link angles",
            got: phi.len(),
            expected: n,
        });
    }
    check_finite("stance foot", &["x", "z"], &base)?;
    check_finite("link angles", &[], phi)?;
    let hip = chain.joint(base, phi, walker.hip_joint());
    let mut segments = Vec::with_capacity(n);
    for (k, link) in chain.links().iter().enumerate() {
        let from = chain.joint(base, phi, k);
        if link.a > 0.0 {
            segments.push([from, chain.joint(base, phi, k + 1)]);
        } else if walker.kind() == ModelKind::FiveLink {
            let h = FIVE_LINK_CAMERA_HEIGHT_M;
            segments.push([
                from,
                [from[0] - h * phi[k].sin(), from[1] + h * phi[k].cos()],
            ]);
        }
    }
    Ok(StickFigure {
        segments,
        stance_foot: base,
        swing_foot: chain.end_effector(base, phi),
        hip,
    })
}

/// The stick figure of a section state x (pre-impact, both feet on `walker`'s terrain): D⁻¹(x)
/// (4.5), drawn by [`stick_figure`]. Errors where D⁻¹ does (a foothold in a gap, a step longer
/// than the legs).
pub fn section_figure(walker: &AnyWalker, x: &[f64]) -> Result<StickFigure, ModelError> {
    let chain = walker.chain();
    let mut q = FullState::<f64>::zeros(chain.dof());
    walker.unproject(x, &mut q)?;
    stick_figure(walker, q.base, &q.phi[..q.n])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::starting_gait;
    use crate::poincare::Settings;

    #[test]
    fn a_section_state_is_drawn_with_both_feet_where_it_puts_them() {
        for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
            let (w, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
            let mut x = gait.x.clone();
            x[0] = 1.5;
            let f = section_figure(&w, &x).unwrap();
            assert!((f.stance_foot[0] - 1.5).abs() < 1e-12, "{kind:?} {f:?}");
            let foothold = x[0] + x[1];
            assert!((f.swing_foot[0] - foothold).abs() < 1e-9, "{kind:?} {f:?}");
            assert!(f.swing_foot[1].abs() < 1e-9, "{kind:?} {f:?}");
            assert!(f.hip[1] > 0.4, "{kind:?} {f:?}");
            let links = if kind == ModelKind::Cgw { 2 } else { 5 };
            assert_eq!(f.segments.len(), links);
            // the segments join up from the stance foot to the swing foot (the torso aside)
            assert_eq!(f.segments[0][0], f.stance_foot);
            assert_eq!(f.segments[links - 1][1], f.swing_foot);
        }
    }

    #[test]
    fn angles_of_another_model_are_an_error_not_a_panic() {
        let w = AnyWalker::new(ModelKind::FiveLink, crate::Terrain::flat()).unwrap();
        let e = stick_figure(&w, [0.0, 0.0], &[0.1, 0.2]).unwrap_err();
        assert!(matches!(e, ModelError::Dimension { got: 2, .. }), "{e}");
        let e = stick_figure(&w, [0.0, 0.0], &[0.1, f64::NAN, 0.0, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, ModelError::NonFinite { .. }), "{e}");
    }
}
