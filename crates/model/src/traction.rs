//! Per-wheel traction of the omniwheel base (docs/formulation.md "Traction
//! rows"): how the ground force the base needs splits over the three wheels,
//! and how the normal load splits by the centre of pressure.
//!
//! An omniwheel's rollers turn freely across its drive direction, so the
//! ground pushes each wheel only along its drive direction `t_i` (up to the
//! rollers' small friction): the wheels' tractions `f_i` satisfy
//! `sum f_i t_i = F` (the horizontal force on the robot) and
//! `sum f_i (p_i x t_i) = tau` (the yaw torque about the base mass), three
//! equations for three unknowns. The normal forces are the robot's normal
//! load `W` split by the barycentric coordinates of the centre of pressure
//! `D` in the wheels' contact triangle (`N_i = W lambda_i(D)`: the moments of
//! the normal forces about `D` vanish). Both are linear, so `|f_i| <= mu N_i`
//! is two linear rows per wheel in the MPC's decision variables.

use crate::error::ModelError;
use crate::omniwheel::Wheel;

/// The linear maps of [`TractionModel::wheel_forces`] (base frame, relative to the base mass).
#[derive(Clone, Debug, PartialEq)]
pub struct TractionModel {
    /// Row `i`: `f_i = split[i] . (F_x, F_y, tau)`, 1 and m⁻¹.
    pub split: [[f64; 3]; 3],
    /// Row `i`: `lambda_i(D) = barycentric[i] . (D_x, D_y, 1)` (`D` relative to the base mass, m⁻¹ and 1).
    pub barycentric: [[f64; 3]; 3],
}

/// One wheel's planned or measured force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelForce {
    /// Traction along the drive direction, N.
    pub tangential_n: f64,
    /// Normal force, N (negative: the CoP is beyond the edge opposite the wheel).
    pub normal_n: f64,
}

impl WheelForce {
    /// `|f| / N`: the friction coefficient this force needs (infinite when `N <= 0` and `f != 0`).
    pub fn friction_needed(&self) -> f64 {
        if self.tangential_n == 0.0 {
            0.0
        } else if self.normal_n <= 0.0 {
            f64::INFINITY
        } else {
            self.tangential_n.abs() / self.normal_n
        }
    }
}

/// The inverse of a 3x3 matrix (`None` when singular).
fn inverse3(a: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let cof =
        |r0: usize, r1: usize, c0: usize, c1: usize| a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
    let c = [
        [cof(1, 2, 1, 2), -cof(1, 2, 0, 2), cof(1, 2, 0, 1)],
        [-cof(0, 2, 1, 2), cof(0, 2, 0, 2), -cof(0, 2, 0, 1)],
        [cof(0, 1, 1, 2), -cof(0, 1, 0, 2), cof(0, 1, 0, 1)],
    ];
    let det = a[0][0] * c[0][0] + a[0][1] * c[0][1] + a[0][2] * c[0][2];
    if !det.is_finite() || det.abs() < 1e-12 {
        return None;
    }
    // inverse = adjugate / det, adjugate = cofactor transposed
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c[j][i] / det;
        }
    }
    Some(inv)
}

impl TractionModel {
    /// The maps of `wheels` (ground frame) relative to `base_mass_m`, the
    /// base mass's position in that frame.
    pub fn new(wheels: &[Wheel; 3], base_mass_m: [f64; 2]) -> Result<Self, ModelError> {
        let p = wheels.each_ref().map(|w| {
            [
                w.contact_m[0] - base_mass_m[0],
                w.contact_m[1] - base_mass_m[1],
            ]
        });
        let t = wheels.each_ref().map(|w| w.drive_direction);
        // columns: wheel i's (t_x, t_y, p x t)
        let forces = [0, 1, 2].map(|r| {
            [0, 1, 2].map(|i| match r {
                0 => t[i][0],
                1 => t[i][1],
                _ => p[i][0] * t[i][1] - p[i][1] * t[i][0],
            })
        });
        let split = inverse3(forces).ok_or_else(|| {
            ModelError::DegenerateSupport(format!(
                "wheel drive directions {t:?} at {p:?} cannot push every force and torque"
            ))
        })?;
        let vertices = [0, 1, 2].map(|r| [0, 1, 2].map(|i| if r < 2 { p[i][r] } else { 1.0 }));
        let barycentric = inverse3(vertices).ok_or_else(|| {
            ModelError::DegenerateSupport(format!("wheel contacts {p:?} are collinear"))
        })?;
        Ok(Self { split, barycentric })
    }

    /// Per wheel, its traction and normal force when the ground pushes the
    /// robot with `force_n` (base frame) and yaw torque `torque_n_m` about the
    /// base mass, with the centre of pressure at `cop_m` (base frame,
    /// relative to the base mass) and the normal load `normal_load_n`.
    pub fn wheel_forces(
        &self,
        force_n: [f64; 2],
        torque_n_m: f64,
        cop_m: [f64; 2],
        normal_load_n: f64,
    ) -> [WheelForce; 3] {
        [0, 1, 2].map(|i| {
            let s = self.split[i];
            let b = self.barycentric[i];
            WheelForce {
                tangential_n: s[0] * force_n[0] + s[1] * force_n[1] + s[2] * torque_n_m,
                normal_n: normal_load_n * (b[0] * cop_m[0] + b[1] * cop_m[1] + b[2]),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::RobotModel;

    #[test]
    fn the_split_forces_add_up_and_the_loads_balance_about_the_cop() {
        let model = RobotModel::pepper().unwrap();
        let traction = model.traction().unwrap();
        let base = model.base_mass_position_m();
        let (force, torque, cop, load) = ([12.0, -5.0], 1.5, [0.03, -0.02], 280.0);
        let f = traction.wheel_forces(force, torque, cop, load);
        let (mut sum, mut moment, mut normal, mut cop_moment) = ([0.0; 2], 0.0, 0.0, [0.0; 2]);
        for (w, wheel) in model.wheels.iter().enumerate() {
            let t = wheel.drive_direction;
            let p = [wheel.contact_m[0] - base[0], wheel.contact_m[1] - base[1]];
            sum[0] += f[w].tangential_n * t[0];
            sum[1] += f[w].tangential_n * t[1];
            moment += f[w].tangential_n * (p[0] * t[1] - p[1] * t[0]);
            normal += f[w].normal_n;
            cop_moment[0] += f[w].normal_n * (p[0] - cop[0]);
            cop_moment[1] += f[w].normal_n * (p[1] - cop[1]);
        }
        assert!((sum[0] - force[0]).abs() < 1e-9 && (sum[1] - force[1]).abs() < 1e-9);
        assert!((moment - torque).abs() < 1e-9);
        assert!((normal - load).abs() < 1e-9);
        assert!(cop_moment[0].abs() < 1e-9 && cop_moment[1].abs() < 1e-9);
        // at a wheel's contact, that wheel carries the whole load
        let p0 = model.wheels[0].contact_m;
        let at = traction.wheel_forces([0.0; 2], 0.0, [p0[0] - base[0], p0[1] - base[1]], load);
        assert!((at[0].normal_n - load).abs() < 1e-9 && at[1].normal_n.abs() < 1e-9);
        assert!(at[1].friction_needed() == 0.0);
    }
}
