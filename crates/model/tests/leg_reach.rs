//! The reach box the MPC bounds `c - b` by: every offset inside it has a leg
//! IK solution, from any posture the loop may be in (the solution of another
//! offset inside it).

use omnimpc_model::{LegReach, RobotModel, RobotSettings, SupportSettings};
use proptest::prelude::*;

fn model_with_pitch(pitch: f64) -> RobotModel {
    let settings = RobotSettings {
        torso_pitch_rad: pitch,
        ..RobotSettings::default()
    };
    RobotModel::new(&settings, &SupportSettings::default()).expect("model")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Random torso pitch, random requested box (up to twice the default, so
    /// that the request often exceeds the leg), random previous posture.
    #[test]
    fn every_offset_inside_the_reach_box_has_an_ik_solution(
        pitch in -0.15f64..0.15,
        request in (0.02f64..0.16, 0.01f64..0.10),
        from in (-1.0f64..1.0, -1.0f64..1.0),
        to in (-1.0f64..1.0, -1.0f64..1.0),
    ) {
        let model = model_with_pitch(pitch);
        let reach = model.leg_reach([request.0, request.1]).expect("reach");
        let (c, h) = (reach.centre_m(), reach.half_widths_m());
        prop_assert!(h[0] <= request.0 && h[1] <= request.1);
        let at = |s: (f64, f64)| [c[0] + s.0 * h[0], c[1] + s.1 * h[1]];
        let previous = model
            .leg
            .inverse(at(from), model.torso_pitch_rad, [0.0; 3])
            .map_err(|e| TestCaseError::fail(format!("{:?}: {e}", at(from))))?;
        let solution = model
            .leg
            .inverse(at(to), model.torso_pitch_rad, previous.angles_rad)
            .map_err(|e| TestCaseError::fail(format!("{:?} from {:?}: {e}", at(to), at(from))))?;
        let (offset, _) = model.leg.body_offset(&solution.angles_rad);
        prop_assert!((offset[0] - at(to)[0]).abs() < 1e-9 && (offset[1] - at(to)[1]).abs() < 1e-9);
    }
}

#[test]
fn the_reach_box_is_tight_where_the_request_exceeds_the_leg() {
    // Upright, 0.1 m to the side is beyond HipRoll's limit: the box shrinks,
    // but keeps at least 85 % of what a 1 mm scan along the axis reaches.
    let model = model_with_pitch(0.0);
    let reach = model.leg_reach([0.1, 0.1]).expect("reach");
    let c = reach.centre_m();
    let mut lateral = 0.0;
    while model
        .leg
        .inverse([c[0], c[1] + lateral + 1e-3], 0.0, [0.0; 3])
        .is_ok()
    {
        lateral += 1e-3;
    }
    let h = reach.half_widths_m();
    assert!(
        h[1] < lateral && h[1] > 0.85 * lateral,
        "{h:?} vs {lateral}"
    );
    assert!(LegReach::unchecked(c, h).contains([c[0] + h[0], c[1] - h[1]]));
}
