//! The body offsets the leg can reach: a box in the base frame, centred on
//! the reference offset, inside the leg IK's reachable set at the torso
//! posture (docs/model.md, "Reach").
//!
//! The MPC bounds the planned `c - b` by this box (every mode) and the
//! actuation clamps the IK's target to the same box, so the IK is only ever
//! asked for an offset it solves.

use crate::error::ModelError;
use crate::kinematics::{LegAngles, LegKinematics};

/// Points checked per side of the box.
const POINTS_PER_SIDE: usize = 12;
/// Shrink factor per rejected trial.
const SHRINK: f64 = 0.9;
/// Trials before giving up (0.9^40: about 1.5 % of the requested box).
const MAX_TRIALS: usize = 40;
/// Half widths a search starts from at most, m: far beyond any leg of a
/// robot of this kind (Pepper's reaches about 0.08 m), so a request of
/// "no limit" (e.g. 1000 m) is searched from here, not given up.
const MAX_HALF_WIDTH_M: f64 = 2.0;
/// Fraction kept of the box that passed the check: the check samples the
/// boundary, the margin covers what lies between the samples.
const MARGIN: f64 = 0.97;

/// An axis-aligned box of body offsets `c - b` (base frame) that the leg IK
/// solves from any posture inside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegReach {
    centre_m: [f64; 2],
    half_widths_m: [f64; 2],
}

impl LegReach {
    /// The largest box of the proportions of `requested_half_widths_m`
    /// (m, forward and lateral), centred on `centre_m` (the reference `c - b`,
    /// base frame), no larger than the request, whose boundary the IK of
    /// `leg` reaches at `torso_pitch_rad`, walking along it from the centre's
    /// solution (as a control loop moves), shrunk by a 3 % margin when the
    /// request itself did not fit. A request wider than 2 m is searched from
    /// 2 m. An error when the inputs are not finite or not even 1.5 % of
    /// the searched box is reachable.
    pub fn inscribed_box(
        leg: &LegKinematics,
        torso_pitch_rad: f64,
        centre_m: [f64; 2],
        requested_half_widths_m: [f64; 2],
    ) -> Result<Self, ModelError> {
        for (what, v) in [
            ("reach centre x", centre_m[0]),
            ("reach centre y", centre_m[1]),
            ("reach half width x", requested_half_widths_m[0]),
            ("reach half width y", requested_half_widths_m[1]),
            ("reach torso pitch", torso_pitch_rad),
        ] {
            if !v.is_finite() || (what.contains("half") && v < 0.0) {
                return Err(ModelError::NotFinite {
                    what: what.to_string(),
                    value: v,
                });
            }
        }
        let centre_solution = leg.inverse(centre_m, torso_pitch_rad, [0.0; 3])?;
        let largest = requested_half_widths_m[0].max(requested_half_widths_m[1]);
        let mut scale = if largest > MAX_HALF_WIDTH_M {
            MAX_HALF_WIDTH_M / largest
        } else {
            1.0
        };
        for trial in 0..MAX_TRIALS {
            let half = requested_half_widths_m.map(|h| h * scale);
            if boundary_reachable(
                leg,
                torso_pitch_rad,
                centre_m,
                half,
                centre_solution.angles_rad,
            ) {
                let kept = if trial == 0 && scale == 1.0 {
                    1.0
                } else {
                    MARGIN
                };
                return Ok(Self {
                    centre_m,
                    half_widths_m: half.map(|h| h * kept),
                });
            }
            scale *= SHRINK;
        }
        Err(ModelError::OutOfReach {
            target_x_m: centre_m[0] + requested_half_widths_m[0],
            target_y_m: centre_m[1] + requested_half_widths_m[1],
            reason: "no box of the requested proportions around the reference offset is reachable"
                .to_string(),
        })
    }

    /// The box `centre_m +- half_widths_m` as given, without checking that the
    /// leg reaches it.
    pub fn unchecked(centre_m: [f64; 2], half_widths_m: [f64; 2]) -> Self {
        Self {
            centre_m,
            half_widths_m,
        }
    }

    /// The box's centre (the reference `c - b`, base frame), m.
    pub fn centre_m(&self) -> [f64; 2] {
        self.centre_m
    }

    /// Half widths of the box (forward, lateral), m.
    pub fn half_widths_m(&self) -> [f64; 2] {
        self.half_widths_m
    }

    /// Whether `offset_m` (base frame) is inside the box.
    pub fn contains(&self, offset_m: [f64; 2]) -> bool {
        (0..2).all(|a| (offset_m[a] - self.centre_m[a]).abs() <= self.half_widths_m[a])
    }

    /// `offset_m` (base frame) moved to the nearest point of the box, and
    /// how far it moved, m (0 inside). Non-finite components become the
    /// centre's.
    pub fn clamp(&self, offset_m: [f64; 2]) -> ([f64; 2], f64) {
        let mut out = [0.0; 2];
        let mut moved2 = 0.0;
        for a in 0..2 {
            let (c, h) = (self.centre_m[a], self.half_widths_m[a]);
            let v = if offset_m[a].is_finite() {
                offset_m[a]
            } else {
                c
            };
            out[a] = v.clamp(c - h, c + h);
            moved2 += (out[a] - v) * (out[a] - v);
        }
        (out, moved2.sqrt())
    }
}

/// Whether the IK reaches every checked point of the box's boundary, walking
/// around it from the centre's solution `start`, and each corner directly
/// from `start` (a plan may jump).
fn boundary_reachable(
    leg: &LegKinematics,
    torso_pitch_rad: f64,
    centre: [f64; 2],
    half: [f64; 2],
    start: LegAngles,
) -> bool {
    let corners = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
    let at = |s: [f64; 2]| [centre[0] + s[0] * half[0], centre[1] + s[1] * half[1]];
    let mut q = start;
    for i in 0..4 {
        let (a, b) = (corners[i], corners[(i + 1) % 4]);
        if leg.inverse(at(a), torso_pitch_rad, start).is_err() {
            return false;
        }
        for j in 0..=POINTS_PER_SIDE {
            let t = j as f64 / POINTS_PER_SIDE as f64;
            let s = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            match leg.inverse(at(s), torso_pitch_rad, q) {
                Ok(solution) => q = solution.angles_rad,
                Err(_) => return false,
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;

    #[test]
    fn pepper_reaches_the_default_box_and_shrinks_a_too_large_one() {
        let model = RobotModel::pepper().expect("model");
        let centre = model.reference_offsets_m()[1];
        let reach =
            LegReach::inscribed_box(&model.leg, model.torso_pitch_rad, centre, [0.08, 0.04])
                .expect("reach");
        assert_eq!(reach.half_widths_m(), [0.08, 0.04]);
        // 0.08 m to the side needs HipRoll beyond its 0.51 rad limit.
        let wide = LegReach::inscribed_box(&model.leg, model.torso_pitch_rad, centre, [0.08, 0.08])
            .expect("reach");
        let h = wide.half_widths_m();
        assert!(h[1] < 0.075 && h[1] > 0.04 && (h[0] / h[1] - 1.0).abs() < 1e-12);
        assert!(
            model
                .leg
                .inverse([centre[0], centre[1] + 0.08], 0.0, [0.0; 3])
                .is_err()
        );
        // "No limit" (the largest limits of the fault runs): the box the leg
        // reaches, as for any too-large request.
        let huge =
            LegReach::inscribed_box(&model.leg, model.torso_pitch_rad, centre, [1000.0, 1000.0])
                .expect("reach");
        let h = huge.half_widths_m();
        assert!(h[1] < 0.075 && h[1] > 0.04 && (h[0] / h[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn clamp_moves_outside_points_to_the_boundary_only() {
        let model = RobotModel::pepper().expect("model");
        let reach =
            LegReach::inscribed_box(&model.leg, 0.0, [0.01, 0.0], [0.08, 0.04]).expect("reach");
        assert_eq!(reach.clamp([0.02, 0.01]), ([0.02, 0.01], 0.0));
        let (p, moved) = reach.clamp([0.2, -0.1]);
        assert!((p[0] - 0.09).abs() < 1e-15 && (p[1] + 0.04).abs() < 1e-15);
        assert!((moved - (0.11f64.powi(2) + 0.06f64.powi(2)).sqrt()).abs() < 1e-12);
        assert_eq!(reach.clamp([f64::NAN, 0.0]).0, [0.01, 0.0]);
        assert!(reach.contains(p) && !reach.contains([0.2, 0.0]));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let model = RobotModel::pepper().expect("model");
        assert!(LegReach::inscribed_box(&model.leg, 0.0, [f64::NAN, 0.0], [0.08, 0.04]).is_err());
        assert!(LegReach::inscribed_box(&model.leg, 0.0, [0.0, 0.0], [-0.08, 0.04]).is_err());
        assert!(LegReach::inscribed_box(&model.leg, 0.0, [1.0, 0.0], [0.08, 0.04]).is_err());
    }
}
