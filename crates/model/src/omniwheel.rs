//! Omniwheel kinematics (docs/math.md §11): base twist <-> wheel speeds.

use crate::error::ModelError;

/// One wheel of the base.
#[derive(Clone, Debug, PartialEq)]
pub struct Wheel {
    /// Joint name (`WheelFL`, `WheelFR`, `WheelB` on Pepper).
    pub name: String,
    /// Contact point (below the wheel centre) in the ground frame, m.
    pub contact_m: [f64; 2],
    /// Height of the wheel centre above the ground frame, m.
    pub centre_height_m: f64,
    /// Yaw of the spin axis `a_i` in the ground frame, rad.
    pub axle_yaw_rad: f64,
    /// Drive direction `t_i = a_i x z` (unit), the direction the rim pushes for a positive spin.
    pub drive_direction: [f64; 2],
    /// Polar angle `theta_i` of the contact seen from the ground frame's origin, rad.
    pub contact_angle_rad: f64,
    /// Distance `d_i` of the contact from the ground frame's origin, m.
    pub contact_distance_m: f64,
}

/// A base twist in the base frame: the velocity of the ground frame's origin and the yaw rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseTwist {
    /// Forward velocity, m/s.
    pub vx_m_s: f64,
    /// Leftward velocity, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
}

/// The 3x3 map `rho * w = K' (vx, vy, wz)` and its inverse.
#[derive(Clone, Debug, PartialEq)]
pub struct OmniwheelKinematics {
    /// Rows: wheels in driver order; columns: vx, vy, wz; rad/s per m/s and per rad/s.
    pub twist_to_wheels: [[f64; 3]; 3],
    /// The inverse map, wheel speeds (rad/s) to (vx, vy, wz).
    pub wheels_to_twist: [[f64; 3]; 3],
    /// Wheel radius, m.
    pub radius_m: f64,
}

impl OmniwheelKinematics {
    /// From the wheels' contacts, drive directions and the common radius.
    pub fn new(wheels: &[Wheel; 3], radius_m: f64) -> Result<Self, ModelError> {
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(ModelError::NotFinite {
                what: "wheel radius (must be > 0)".to_string(),
                value: radius_m,
            });
        }
        let mut k = [[0.0; 3]; 3];
        for (row, w) in k.iter_mut().zip(wheels.iter()) {
            let [tx, ty] = w.drive_direction;
            let [x, y] = w.contact_m;
            *row = [tx / radius_m, ty / radius_m, (x * ty - y * tx) / radius_m];
        }
        let inverse = invert3(&k)?;
        Ok(Self {
            twist_to_wheels: k,
            wheels_to_twist: inverse,
            radius_m,
        })
    }

    /// Wheel speeds (rad/s, driver order) that produce `twist`.
    pub fn wheel_speeds(&self, twist: &BaseTwist) -> [f64; 3] {
        let v = [twist.vx_m_s, twist.vy_m_s, twist.wz_rad_s];
        let k = &self.twist_to_wheels;
        [
            k[0][0] * v[0] + k[0][1] * v[1] + k[0][2] * v[2],
            k[1][0] * v[0] + k[1][1] * v[1] + k[1][2] * v[2],
            k[2][0] * v[0] + k[2][1] * v[1] + k[2][2] * v[2],
        ]
    }

    /// The base twist that wheel speeds `w` (rad/s, driver order) produce (odometry).
    pub fn twist(&self, w: &[f64; 3]) -> BaseTwist {
        let m = &self.wheels_to_twist;
        BaseTwist {
            vx_m_s: m[0][0] * w[0] + m[0][1] * w[1] + m[0][2] * w[2],
            vy_m_s: m[1][0] * w[0] + m[1][1] * w[1] + m[1][2] * w[2],
            wz_rad_s: m[2][0] * w[0] + m[2][1] * w[1] + m[2][2] * w[2],
        }
    }
}

fn invert3(a: &[[f64; 3]; 3]) -> Result<[[f64; 3]; 3], ModelError> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]
    };
    let det = a[0][0] * c(0, 0) + a[0][1] * c(0, 1) + a[0][2] * c(0, 2);
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if !det.is_finite() || det.abs() <= 1e-9 * scale.powi(3) {
        return Err(ModelError::SingularWheelMap { determinant: det });
    }
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            inv[j][i] = c(i, j) / det;
        }
    }
    Ok(inv)
}
