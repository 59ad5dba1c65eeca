//! Synthetic sensor signals from closed-form motions of a rigid base, shared by
//! the observer's integration tests. Nothing here uses the observer's own code:
//! the IMU readings come from the base's pose as a function of time (specific
//! force and body rate by central differences of the closed form), the wheel
//! speeds from the base's twist through the model's omniwheel map.

#![allow(dead_code)]

use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::{BaseTwist, RobotModel};

/// Control period of the tests, ns (10 ms).
pub const PERIOD_NS: u64 = 10_000_000;
/// Control period, s.
pub const PERIOD_S: f64 = 0.01;
/// Height of the IMU above the ground frame's origin (docs/pepper.md: about 7 cm), m.
pub const IMU_HEIGHT_M: f64 = 0.07;

pub type Mat3 = [[f64; 3]; 3];

pub fn pepper() -> RobotModel {
    RobotModel::pepper().expect("the built-in Pepper model loads")
}

pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub fn transpose(a: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[j][i];
        }
    }
    m
}

pub fn apply(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// Rotation by `angle` about the unit `axis`.
pub fn rotation(axis: [f64; 3], angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = axis;
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

/// Orientation of the ground plane in the gravity-aligned world frame: the plane
/// descends by `inclination` towards `downhill_heading` (its normal leans that way).
pub fn slope_rotation(inclination: f64, downhill_heading: f64) -> Mat3 {
    rotation(
        [-downhill_heading.sin(), downhill_heading.cos(), 0.0],
        inclination,
    )
}

/// Pose of the rigid base: orientation (base to gravity-aligned world) and the
/// position of the ground frame's origin (`base_footprint`) in that world frame.
#[derive(Clone, Copy, Debug)]
pub struct BasePose {
    pub rotation: Mat3,
    pub origin_m: [f64; 3],
}

/// The base on a slope, at planar position `position_m` (in the ground plane),
/// yaw `yaw`, tilted by `psi` about the support-triangle edge through `edge_point_m`
/// (ground frame, i.e. base_footprint coordinates) with outward normal `edge_normal`
/// (base yaw frame).
pub fn base_pose(
    slope: (f64, f64),
    position_m: [f64; 2],
    yaw: f64,
    edge_point_m: [f64; 2],
    edge_normal: [f64; 2],
    psi: f64,
) -> BasePose {
    let r_slope = slope_rotation(slope.0, slope.1);
    let r_yaw = rotation([0.0, 0.0, 1.0], yaw);
    // Rotation about the edge line: axis z x n leans the base towards n.
    let r_tilt = rotation([-edge_normal[1], edge_normal[0], 0.0], psi);
    let e = [edge_point_m[0], edge_point_m[1], 0.0];
    // Ground frame origin after rotating about the edge: e + R_tilt (0 - e).
    let back = apply(&r_tilt, [-e[0], -e[1], -e[2]]);
    let origin_in_yaw = [e[0] + back[0], e[1] + back[1], e[2] + back[2]];
    let origin_in_ground = apply(&r_yaw, origin_in_yaw);
    let origin_ground = [
        origin_in_ground[0] + position_m[0],
        origin_in_ground[1] + position_m[1],
        origin_in_ground[2],
    ];
    BasePose {
        rotation: mat_mul(&r_slope, &mat_mul(&r_yaw, &r_tilt)),
        origin_m: apply(&r_slope, origin_ground),
    }
}

/// The IMU's readings (specific force, body rate; base frame) at time `t` for a
/// motion given as a closed form `pose(t)`, gravity `g` along the world's -z.
pub fn imu_reading(pose: &dyn Fn(f64) -> BasePose, t: f64, g: f64) -> ([f64; 3], [f64; 3]) {
    let h = 1e-4;
    let imu = |t: f64| {
        let p = pose(t);
        let offset = apply(&p.rotation, [0.0, 0.0, IMU_HEIGHT_M]);
        [0, 1, 2].map(|i| p.origin_m[i] + offset[i])
    };
    let (before, now, after) = (imu(t - h), imu(t), imu(t + h));
    let acceleration = [0, 1, 2].map(|i| (after[i] - 2.0 * now[i] + before[i]) / (h * h));
    let r = pose(t).rotation;
    let rt = transpose(&r);
    let specific = apply(&rt, [acceleration[0], acceleration[1], acceleration[2] + g]);
    // omega^ = R^T R', R' by central difference.
    let (rb, ra) = (pose(t - h).rotation, pose(t + h).rotation);
    let mut rdot = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            rdot[i][j] = (ra[i][j] - rb[i][j]) / (2.0 * h);
        }
    }
    let w = mat_mul(&rt, &rdot);
    let gyro = [
        0.5 * (w[2][1] - w[1][2]),
        0.5 * (w[0][2] - w[2][0]),
        0.5 * (w[1][0] - w[0][1]),
    ];
    (specific, gyro)
}

/// Wheel speeds that produce `twist` (base frame, ground-frame origin).
pub fn wheel_speeds(model: &RobotModel, twist: BaseTwist) -> [f64; 3] {
    model.omniwheel.wheel_speeds(&twist)
}

/// A frame at `k` periods with the given readings.
pub fn frame(
    k: u64,
    wheels: [f64; 3],
    legs: [f64; 3],
    accelerometer: [f64; 3],
    gyroscope: [f64; 3],
) -> SensorFrame {
    SensorFrame {
        timestamp_ns: k * PERIOD_NS,
        wheel_speeds_rad_s: wheels,
        leg_joint_positions_rad: legs,
        imu_accelerometer_m_s2: accelerometer,
        imu_gyroscope_rad_s: gyroscope,
    }
}

/// A deterministic standard-normal generator (xorshift64* and Box-Muller).
pub struct Gaussian(u64);

impl Gaussian {
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }

    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

pub fn deg(x: f64) -> f64 {
    x.to_radians()
}
