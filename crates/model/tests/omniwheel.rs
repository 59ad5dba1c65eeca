//! Omniwheel kinematics (docs/math.md §11).

use omnimpc_model::{BaseTwist, RobotModel};
use proptest::prelude::*;

#[test]
fn map_matches_math_section_11() {
    let model = RobotModel::pepper().expect("built-in model");
    let expected = [
        [12.5667, -6.7940, -2.5593],
        [-12.5667, -6.7940, -2.5593],
        [0.0000, 14.2857, -2.4286],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (model.omniwheel.twist_to_wheels[i][j] - expected[i][j]).abs() < 1e-3,
                "K[{i}][{j}] = {}",
                model.omniwheel.twist_to_wheels[i][j]
            );
        }
    }
    let w = model.omniwheel.wheel_speeds(&BaseTwist {
        vx_m_s: 0.5,
        vy_m_s: 0.0,
        wz_rad_s: 0.0,
    });
    assert!((w[0] - 6.283).abs() < 1e-3 && (w[1] + 6.283).abs() < 1e-3 && w[2].abs() < 1e-9);
}

#[test]
fn wheel_rim_speed_is_the_contact_velocity_along_the_drive_direction() {
    // Independent check: the contact point of wheel i moves with v + wz x r_i;
    // its component along t_i divided by the radius is the wheel speed.
    let model = RobotModel::pepper().expect("built-in model");
    let twist = BaseTwist {
        vx_m_s: 0.2,
        vy_m_s: -0.1,
        wz_rad_s: 0.7,
    };
    let w = model.omniwheel.wheel_speeds(&twist);
    for (k, wheel) in model.wheels.iter().enumerate() {
        let [x, y] = wheel.contact_m;
        let v = [
            twist.vx_m_s - twist.wz_rad_s * y,
            twist.vy_m_s + twist.wz_rad_s * x,
        ];
        let t = wheel.drive_direction;
        let expected = (v[0] * t[0] + v[1] * t[1]) / model.omniwheel.radius_m;
        assert!((w[k] - expected).abs() < 1e-12);
    }
}

proptest! {
    #[test]
    fn inverse_after_forward_is_identity(vx in -1.0..1.0f64, vy in -1.0..1.0f64, wz in -3.0..3.0f64) {
        let model = RobotModel::pepper().expect("built-in model");
        let twist = BaseTwist { vx_m_s: vx, vy_m_s: vy, wz_rad_s: wz };
        let back = model.omniwheel.twist(&model.omniwheel.wheel_speeds(&twist));
        prop_assert!((back.vx_m_s - vx).abs() < 1e-12);
        prop_assert!((back.vy_m_s - vy).abs() < 1e-12);
        prop_assert!((back.wz_rad_s - wz).abs() < 1e-12);
    }
}
