//! Tilting about one edge of the support triangle (docs/math.md §5).

use crate::reduced::ReducedModel;
use crate::support::TriangleEdge;

/// Which inertia the tilt model uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TiltInertia {
    /// `I_e = sum m_j (h_j^2 + u_j^2)`: point masses at their distance from the edge (default).
    #[default]
    WithEdgeDistance,
    /// `I_e = sum m_j h_j^2`: neglects the horizontal distances (2-3 % off for Pepper).
    HeightsOnly,
}

/// The linearised tilt dynamics about one edge:
///
/// ```text
/// psi'' = omega_sq psi
///       + sum_j position_gain[j] * n.(p_j - b)
///       + sum_j acceleration_gain[j] * n.p_j''
///       + constant
/// ```
///
/// with `n` the edge's outward normal, `p_j` the masses' horizontal positions,
/// `b` the base mass's (the edge moves with the base), all in the ground frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TiltModel {
    /// The edge.
    pub edge: TriangleEdge,
    /// `I_e`, kg m².
    pub inertia_kg_m2: f64,
    /// `omega^2 = (-gz) S / I_e`, s⁻².
    pub omega_sq: f64,
    /// `(-gz) m_j / I_e` per mass, s⁻² per m.
    pub position_gain: Vec<f64>,
    /// `-m_j h_j / I_e` per mass, rad per m.
    pub acceleration_gain: Vec<f64>,
    /// `(S g_n - (-gz) M delta) / I_e` with `delta = n.(edge - b)`, rad/s².
    pub constant: f64,
}

impl TiltModel {
    /// The tilt model about `edge` (given relative to the base mass, in the
    /// base's yaw frame, as [`crate::RobotModel::support_triangle`] gives it),
    /// with the masses at `offsets_m` from the base mass (`offsets_m[0]` = 0),
    /// and gravity `gravity_m_s2` expressed in the same frame.
    pub fn new(
        reduced: &ReducedModel,
        edge: &TriangleEdge,
        offsets_m: &[[f64; 2]],
        gravity_m_s2: [f64; 3],
        inertia: TiltInertia,
    ) -> Self {
        let n = edge.normal;
        let gz = -gravity_m_s2[2];
        let delta = n[0] * edge.start_m[0] + n[1] * edge.start_m[1];
        let s = reduced.sum_mass_height();
        let total = reduced.total_mass_kg();
        let mut inertia_kg_m2 = 0.0;
        for (m, r) in reduced
            .masses
            .iter()
            .zip(offsets_m.iter().chain(std::iter::repeat(&[0.0, 0.0])))
        {
            let u = n[0] * r[0] + n[1] * r[1] - delta;
            inertia_kg_m2 += m.mass_kg
                * (m.height_m * m.height_m
                    + match inertia {
                        TiltInertia::WithEdgeDistance => u * u,
                        TiltInertia::HeightsOnly => 0.0,
                    });
        }
        let g_n = n[0] * gravity_m_s2[0] + n[1] * gravity_m_s2[1];
        Self {
            edge: *edge,
            inertia_kg_m2,
            omega_sq: gz * s / inertia_kg_m2,
            position_gain: reduced
                .masses
                .iter()
                .map(|m| gz * m.mass_kg / inertia_kg_m2)
                .collect(),
            acceleration_gain: reduced
                .masses
                .iter()
                .map(|m| -m.mass_kg * m.height_m / inertia_kg_m2)
                .collect(),
            constant: (s * g_n - gz * total * delta) / inertia_kg_m2,
        }
    }

    /// `omega`, the tilt's divergence rate, rad/s.
    pub fn omega_rad_s(&self) -> f64 {
        self.omega_sq.sqrt()
    }

    /// `psi''` for tilt `psi_rad`, mass offsets from the base `offsets_m`
    /// (ground frame, base first) and accelerations `accelerations_m_s2`, rad/s².
    pub fn tilt_acceleration(
        &self,
        psi_rad: f64,
        offsets_m: &[[f64; 2]],
        accelerations_m_s2: &[[f64; 2]],
    ) -> f64 {
        let n = self.edge.normal;
        let mut out = self.omega_sq * psi_rad + self.constant;
        for (k, (r, a)) in offsets_m.iter().zip(accelerations_m_s2).enumerate() {
            out += self.position_gain.get(k).copied().unwrap_or(0.0) * (n[0] * r[0] + n[1] * r[1]);
            out +=
                self.acceleration_gain.get(k).copied().unwrap_or(0.0) * (n[0] * a[0] + n[1] * a[1]);
        }
        out
    }

    /// Static tip angle of the rigid robot about this edge, rad: the tilt at
    /// which the whole CoM is above the edge, `atan(distance / height)`.
    pub fn static_tip_angle_rad(
        reduced: &ReducedModel,
        edge: &TriangleEdge,
        offsets_m: &[[f64; 2]],
    ) -> f64 {
        let total = reduced.total_mass_kg();
        let mut com = [0.0; 2];
        for (m, r) in reduced.masses.iter().zip(offsets_m) {
            com[0] += m.mass_kg * r[0] / total;
            com[1] += m.mass_kg * r[1] / total;
        }
        let distance = -edge.signed_distance(com);
        distance.atan2(reduced.com_height_m())
    }
}
