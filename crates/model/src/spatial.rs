//! Small fixed-size 3-D helpers (vectors, rotations, rigid transforms) used by
//! the kinematic tree. Plain arrays keep the per-cycle kinematics free of
//! allocation and of any heavier linear-algebra type.

/// A 3-vector.
pub type Vec3 = [f64; 3];

/// A 3x3 rotation matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

pub(crate) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

pub(crate) fn mat_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

pub(crate) fn mat_t_vec(m: &Mat3, v: Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

pub(crate) fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[j][i];
        }
    }
    out
}

pub(crate) const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Rotation from URDF roll-pitch-yaw (fixed axes x, y, z: `R = Rz(yaw) Ry(pitch) Rx(roll)`).
pub(crate) fn rotation_rpy(rpy: Vec3) -> Mat3 {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
pub(crate) fn rotation_axis_angle(axis: Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

/// A rigid transform: `p_parent = rotation * p_child + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation of the child frame in the parent frame.
    pub rotation: Mat3,
    /// Origin of the child frame in the parent frame (m).
    pub translation: Vec3,
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        rotation: IDENTITY,
        translation: [0.0; 3],
    };

    /// From a URDF origin (xyz, rpy).
    pub(crate) fn from_xyz_rpy(xyz: Vec3, rpy: Vec3) -> Self {
        Self {
            rotation: rotation_rpy(rpy),
            translation: xyz,
        }
    }

    /// A pure rotation about `axis` (unit) by `angle` (rad).
    pub(crate) fn rotation_about(axis: Vec3, angle: f64) -> Self {
        Self {
            rotation: rotation_axis_angle(axis, angle),
            translation: [0.0; 3],
        }
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            rotation: mat_mul(&self.rotation, &other.rotation),
            translation: add(mat_vec(&self.rotation, other.translation), self.translation),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Transform {
        let rt = transpose(&self.rotation);
        Transform {
            rotation: rt,
            translation: scale(mat_vec(&rt, self.translation), -1.0),
        }
    }

    /// Map a point of the child frame into the parent frame.
    pub fn apply(&self, point: Vec3) -> Vec3 {
        add(mat_vec(&self.rotation, point), self.translation)
    }

    /// Map a direction of the child frame into the parent frame.
    pub fn apply_direction(&self, direction: Vec3) -> Vec3 {
        mat_vec(&self.rotation, direction)
    }

    /// Map a point of the parent frame into the child frame.
    pub fn apply_inverse(&self, point: Vec3) -> Vec3 {
        mat_t_vec(&self.rotation, sub(point, self.translation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_yaw_only_is_rotation_about_z() {
        let r = rotation_rpy([0.0, 0.0, 0.3]);
        let z = rotation_axis_angle([0.0, 0.0, 1.0], 0.3);
        for i in 0..3 {
            for j in 0..3 {
                assert!((r[i][j] - z[i][j]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn transform_inverse_round_trips() {
        let t = Transform::from_xyz_rpy([0.1, -0.2, 0.3], [0.2, -0.4, 1.1]);
        let p = [0.5, 0.7, -0.9];
        let q = t.inverse().apply(t.apply(p));
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() < 1e-14);
        }
        let back = t.apply_inverse(t.apply(p));
        for k in 0..3 {
            assert!((p[k] - back[k]).abs() < 1e-14);
        }
    }
}
