//! Leg forward and inverse kinematics.

use omnimpc_model::{ModelError, RobotModel};

fn pepper() -> RobotModel {
    RobotModel::pepper().expect("built-in model")
}

#[test]
fn zero_posture_puts_the_upper_body_above_the_base() {
    let model = pepper();
    let c = model.leg.upper_body_com(&[0.0; 3]);
    // docs/pepper.md: upper body CoM (0.0187, 0, 0.7972) in the zero posture.
    assert!((c[0] - 0.0187).abs() < 2e-4 && c[1].abs() < 1e-12 && (c[2] - 0.7972).abs() < 2e-4);
}

#[test]
fn joint_signs_follow_the_urdf() {
    let model = pepper();
    let (rest, _) = model.leg.body_offset(&[0.0; 3]);
    // Positive KneePitch or HipPitch leans the upper body backward (-x).
    let (knee, _) = model.leg.body_offset(&[0.1, 0.0, 0.0]);
    let (hip, _) = model.leg.body_offset(&[0.0, 0.1, 0.0]);
    assert!(knee[0] < rest[0] - 0.02, "knee {knee:?}");
    assert!(hip[0] < rest[0] - 0.01, "hip {hip:?}");
    // Positive HipRoll leans it to the left (+y).
    let (roll, _) = model.leg.body_offset(&[0.0, 0.0, 0.1]);
    assert!(roll[1] > 0.005, "roll {roll:?}");
}

#[test]
fn small_knee_rotation_matches_the_lever_arm() {
    // Independent expectation: rotating the rigid upper body by a small angle q
    // about the knee axis (height 0.334 m) moves its CoM by -(h_c - 0.334) q in x.
    let model = pepper();
    let q = 1e-4;
    let c0 = model.leg.upper_body_com(&[0.0; 3]);
    let c1 = model.leg.upper_body_com(&[q, 0.0, 0.0]);
    let expected = -(c0[2] - 0.334) * q;
    assert!(
        ((c1[0] - c0[0]) - expected).abs() < 1e-8,
        "{} vs {}",
        c1[0] - c0[0],
        expected
    );
}

#[test]
fn inverse_after_forward_returns_the_angles_on_a_grid() {
    let model = pepper();
    let (lower, upper) = model.leg.limits_rad();
    let steps = 7;
    let mut worst: f64 = 0.0;
    for i in 0..steps {
        for j in 0..steps {
            for k in 0..steps {
                let f = |idx: usize, n: usize| {
                    0.9 * (lower[idx] + (upper[idx] - lower[idx]) * n as f64 / (steps - 1) as f64)
                };
                let angles = [f(0, i), f(1, j), f(2, k)];
                let (offset, _) = model.leg.body_offset(&angles);
                let lean = model.leg.torso_lean(&angles);
                let pitch = lean[0].asin();
                let solution = model
                    .leg
                    .inverse(offset, pitch, [0.0; 3])
                    .unwrap_or_else(|e| panic!("IK failed at {angles:?}: {e}"));
                for m in 0..3 {
                    worst = worst.max((solution.angles_rad[m] - angles[m]).abs());
                }
            }
        }
    }
    assert!(worst < 1e-9, "largest angle error {worst:e} rad");
}

#[test]
fn upright_inverse_keeps_the_height_nearly_constant() {
    // With the torso held upright the CoM height changes only to second order.
    let model = pepper();
    let h0 = model.reduced.masses[1].height_m;
    let solution = model
        .leg
        .inverse([0.05, 0.02], 0.0, [0.0; 3])
        .expect("reachable");
    let (offset, height) = model.leg.body_offset(&solution.angles_rad);
    assert!((offset[0] - 0.05).abs() < 1e-12 && (offset[1] - 0.02).abs() < 1e-12);
    assert!((height - h0).abs() < 0.01, "height {height} vs {h0}");
}

#[test]
fn unreachable_offsets_are_typed_errors() {
    let model = pepper();
    match model.leg.inverse([0.5, 0.0], 0.0, [0.0; 3]) {
        Err(ModelError::OutOfReach {
            target_x_m, reason, ..
        }) => {
            assert_eq!(target_x_m, 0.5);
            assert!(
                reason.contains("limit") || reason.contains("residual"),
                "{reason}"
            );
        }
        other => panic!("expected OutOfReach, got {other:?}"),
    }
    assert!(matches!(
        model.leg.inverse([f64::NAN, 0.0], 0.0, [0.0; 3]),
        Err(ModelError::NotFinite { .. })
    ));
}
