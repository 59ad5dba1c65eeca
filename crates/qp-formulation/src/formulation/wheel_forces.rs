//! The wheels' forces a plan sample asks for (what the traction rows bound).

use omnimpc_model::{TractionModel, WheelForce};

use super::types::PlanSample;

impl PlanSample {
    /// Per wheel, the traction and normal force this sample needs under
    /// `gravity_m_s2` (ground frame): the ground force `sum m_j a_j - M g_h`
    /// (`masses_kg` the model's point masses, base first) and the CoP in the
    /// planned base frame, split by `traction`
    /// ([`omnimpc_model::RobotModel::traction`]); the yaw torque left out,
    /// as in the traction rows.
    pub fn wheel_forces(
        &self,
        traction: &TractionModel,
        masses_kg: &[f64],
        gravity_m_s2: [f64; 3],
    ) -> [WheelForce; 3] {
        let total: f64 = masses_kg.iter().sum();
        let mut force = [-total * gravity_m_s2[0], -total * gravity_m_s2[1]];
        for (m, state) in masses_kg.iter().zip(&self.masses) {
            force[0] += m * state.acceleration_m_s2[0];
            force[1] += m * state.acceleration_m_s2[1];
        }
        let (s, c) = self.yaw_rad.sin_cos();
        let to_base = |v: [f64; 2]| [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
        let b = self.masses.first().map_or([0.0; 2], |m| m.position_m);
        let cop = to_base([self.cop_m[0] - b[0], self.cop_m[1] - b[1]]);
        traction.wheel_forces(to_base(force), 0.0, cop, -total * gravity_m_s2[2])
    }
}
