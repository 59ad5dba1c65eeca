//! Frame validation names the frame, field, index and device, and uses the
//! documented Pepper limits.

use omnimpc_hw_interface::{
    CommandFrame, CommandLimits, FrameError, HwError, LEG_JOINT_NAMES, SensorFrame, SensorLimits,
    WHEEL_NAMES,
};

fn at_rest() -> SensorFrame {
    SensorFrame {
        timestamp_ns: 1,
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..SensorFrame::default()
    }
}

#[test]
fn a_robot_at_rest_and_at_its_joint_limits_is_valid() {
    let limits = SensorLimits::default();
    assert_eq!(at_rest().validate(&limits), Ok(()));
    let mut f = at_rest();
    f.leg_joint_positions_rad = [0.514872, -1.03847, 0.514872];
    f.wheel_speeds_rad_s = [25.0, -25.0, 0.0];
    f.imu_accelerometer_m_s2 = [16.0 * 9.80665, -16.0 * 9.80665, 0.0];
    f.imu_gyroscope_rad_s = [35.0, -35.0, 0.0];
    assert_eq!(f.validate(&limits), Ok(()));
    let c = CommandFrame {
        timestamp_ns: 1,
        wheel_speed_targets_rad_s: [20.0, -20.0, 0.0],
        leg_joint_targets_rad: [-0.514872, 1.03847, -0.514872],
    };
    assert_eq!(c.validate(&CommandLimits::default()), Ok(()));
}

#[test]
fn every_sensor_field_and_index_is_named_when_not_finite() {
    let limits = SensorLimits::default();
    let accel = ["AccelerometerX", "AccelerometerY", "AccelerometerZ"];
    let gyro = ["GyroscopeX", "GyroscopeY", "GyroscopeZ"];
    type Setter = fn(&mut SensorFrame, usize, f64);
    let fields: [(&str, [&str; 3], Setter); 4] = [
        ("wheel_speeds_rad_s", WHEEL_NAMES, |f, i, v| {
            f.wheel_speeds_rad_s[i] = v
        }),
        ("leg_joint_positions_rad", LEG_JOINT_NAMES, |f, i, v| {
            f.leg_joint_positions_rad[i] = v
        }),
        ("imu_accelerometer_m_s2", accel, |f, i, v| {
            f.imu_accelerometer_m_s2[i] = v
        }),
        ("imu_gyroscope_rad_s", gyro, |f, i, v| {
            f.imu_gyroscope_rad_s[i] = v
        }),
    ];
    for (name, devices, set) in fields {
        for index in 0..3 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut f = at_rest();
                set(&mut f, index, bad);
                let err = f.validate(&limits).unwrap_err();
                let text = err.to_string();
                assert!(
                    text.starts_with(&format!("SensorFrame.{name}[{index}] ({})", devices[index])),
                    "{text}"
                );
                assert!(
                    matches!(err, FrameError::NotFinite { field, index: i, .. } if field == name && i == index)
                );
            }
        }
    }
}

#[test]
fn impossible_values_are_out_of_range_with_the_bound() {
    let limits = SensorLimits::default();
    let mut f = at_rest();
    f.imu_accelerometer_m_s2[2] = 17.0 * 9.80665;
    assert!(matches!(
        f.validate(&limits),
        Err(FrameError::OutOfRange { field: "imu_accelerometer_m_s2", index: 2, device: "AccelerometerZ", max, .. })
            if (max - 16.0 * 9.80665).abs() < 1e-9
    ));
    let mut f = at_rest();
    f.leg_joint_positions_rad[2] = -(0.514872 + 0.06);
    let err = f.validate(&limits).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "SensorFrame.leg_joint_positions_rad[2] (HipRoll) = {} is out of range [{}, {}]",
            -(0.514872 + 0.06),
            -(0.514872 + 0.05),
            0.514872 + 0.05
        )
    );
    let mut f = at_rest();
    f.imu_gyroscope_rad_s[0] = 35.5;
    assert!(matches!(
        f.validate(&limits),
        Err(FrameError::OutOfRange {
            device: "GyroscopeX",
            ..
        })
    ));
    // Tighter limits are honoured.
    let tight = SensorLimits {
        max_wheel_speed_rad_s: 1.0,
        ..SensorLimits::default()
    };
    let mut f = at_rest();
    f.wheel_speeds_rad_s[2] = -1.5;
    assert!(matches!(
        f.validate(&tight),
        Err(FrameError::OutOfRange {
            device: "WheelB",
            min: -1.0,
            ..
        })
    ));
}

#[test]
fn command_targets_are_checked_without_tolerance() {
    let limits = CommandLimits::default();
    let mut c = CommandFrame::default();
    c.leg_joint_targets_rad[0] = 0.514872 + 1e-9;
    let err = c.validate(&limits).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("CommandFrame.leg_joint_targets_rad[0] (KneePitch)"),
        "{err}"
    );
    let mut c = CommandFrame::default();
    c.wheel_speed_targets_rad_s[1] = f64::NAN;
    assert!(matches!(
        c.validate(&limits),
        Err(FrameError::NotFinite {
            field: "wheel_speed_targets_rad_s",
            index: 1,
            device: "WheelFR",
            ..
        })
    ));
}

#[test]
fn a_frame_error_becomes_an_hw_error_naming_the_field() {
    let mut f = at_rest();
    f.wheel_speeds_rad_s[0] = 30.0;
    let hw: HwError = f.validate(&SensorLimits::default()).unwrap_err().into();
    assert_eq!(
        hw,
        HwError::OutOfRange {
            field: "SensorFrame.wheel_speeds_rad_s[0] (WheelFL)".into(),
            value: 30.0,
            min: -25.0,
            max: 25.0
        }
    );
}
