//! The terrain the robot side last saw (perception's elevation map), to check the steps the
//! controller walks while its planner is gone: a step of the last plan is taken only if its
//! foothold lands on ground the map has mapped, as ground, at the height it had when the plan
//! arrived. Otherwise the controller takes its capture step at that touchdown instead
//! (issue 15: "link or planner loss must not walk the robot into what its plan never saw").

/// A cell's flag: not seen yet, ground, or a gap (as `terrain/map`'s `flags`).
pub const UNKNOWN: u8 = 0;
pub const GROUND: u8 = 1;
pub const GAP: u8 = 2;

/// A 1-D elevation map: cells of `dx` from the centre `x0` of cell 0.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundMap {
    pub x0: f64,
    pub dx: f64,
    pub heights: Vec<f64>,
    pub flags: Vec<u8>,
}

impl GroundMap {
    /// The cells under a foot at `x` ± `half_width`, or why there are none.
    fn cells(&self, x: f64, half_width: f64) -> Result<std::ops::RangeInclusive<usize>, String> {
        let n = self.flags.len().min(self.heights.len());
        let index = |x: f64| ((x - self.x0) / self.dx).round();
        let (a, b) = (index(x - half_width), index(x + half_width));
        if !(self.dx > 0.0 && a.is_finite() && b.is_finite()) || a < 0.0 || b >= n as f64 {
            let last = self.x0 + self.dx * n.saturating_sub(1) as f64;
            return Err(format!(
                "the foothold x = {x:.3} m is outside the map [{:.3}, {last:.3}] m",
                self.x0
            ));
        }
        Ok(a as usize..=b as usize)
    }

    /// Why a foot at `x` (± `half_width`) would not stand on mapped ground at the height it had
    /// in `then` (the map when the plan arrived; within `tolerance`), if it would not.
    pub fn unsafe_foothold(
        &self,
        x: f64,
        half_width: f64,
        then: Option<&GroundMap>,
        tolerance: f64,
    ) -> Option<String> {
        let cells = match self.cells(x, half_width) {
            Ok(c) => c,
            Err(why) => return Some(why),
        };
        for i in cells {
            let at = self.x0 + self.dx * i as f64;
            match self.flags[i] {
                GROUND => {}
                GAP => {
                    return Some(format!(
                        "the foothold x = {x:.3} m is over a gap (at {at:.3} m)"
                    ))
                }
                _ => {
                    return Some(format!(
                        "the foothold x = {x:.3} m is on unmapped terrain (at {at:.3} m)"
                    ))
                }
            }
            let Some(then) = then else { continue };
            let was = (((at - then.x0) / then.dx).round() as isize)
                .try_into()
                .ok()
                .filter(|&j: &usize| j < then.flags.len().min(then.heights.len()));
            match was {
                Some(j) if then.flags[j] == GROUND => {
                    let dz = self.heights[i] - then.heights[j];
                    if dz.abs() > tolerance {
                        return Some(format!(
                            "the ground at the foothold x = {x:.3} m moved by {dz:+.3} m since the plan"
                        ));
                    }
                }
                _ => {
                    return Some(format!(
                        "the foothold x = {x:.3} m was not mapped ground when the plan was made"
                    ))
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(flags: &[u8], heights: &[f64]) -> GroundMap {
        GroundMap {
            x0: 0.0,
            dx: 0.1,
            heights: heights.to_vec(),
            flags: flags.to_vec(),
        }
    }

    #[test]
    fn a_foothold_must_be_on_mapped_ground_at_the_height_the_plan_saw() {
        let now = map(
            &[1, 1, 1, 2, 2, 1, 0, 0],
            &[0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        assert_eq!(now.unsafe_foothold(0.1, 0.02, None, 0.02), None);
        let gap = now.unsafe_foothold(0.3, 0.02, None, 0.02).unwrap();
        assert!(gap.contains("gap"), "{gap}");
        // the foot's half width reaches into the gap
        assert!(now.unsafe_foothold(0.24, 0.04, None, 0.02).is_some());
        let unmapped = now.unsafe_foothold(0.6, 0.0, None, 0.02).unwrap();
        assert!(unmapped.contains("unmapped"), "{unmapped}");
        let outside = now.unsafe_foothold(1.5, 0.0, None, 0.02).unwrap();
        assert!(outside.contains("outside the map"), "{outside}");
        let before = now.unsafe_foothold(-0.3, 0.0, None, 0.02).unwrap();
        assert!(before.contains("outside the map"), "{before}");
        // against the map the plan saw: cell 2 rose by 5 cm, cell 5 was unknown then
        let then = map(&[1, 1, 1, 2, 2, 0, 0, 0], &[0.0; 8]);
        let moved = now.unsafe_foothold(0.2, 0.0, Some(&then), 0.02).unwrap();
        assert!(moved.contains("moved by +0.050"), "{moved}");
        assert_eq!(now.unsafe_foothold(0.1, 0.0, Some(&then), 0.02), None);
        let new = now.unsafe_foothold(0.5, 0.0, Some(&then), 0.02).unwrap();
        assert!(
            new.contains("not mapped ground when the plan was made"),
            "{new}"
        );
    }
}
