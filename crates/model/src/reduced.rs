//! The reduced n-mass model (docs/math.md §2): point masses at constant heights.

/// One point mass of the reduced model.
#[derive(Clone, Debug, PartialEq)]
pub struct PointMass {
    /// Name (`base`, `upper_body`, `robot`, or a configured group name).
    pub name: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Constant height above the ground plane, m.
    pub height_m: f64,
    /// Horizontal position in the ground frame at the reference posture
    /// (all leg joints at zero), m.
    pub reference_position_m: [f64; 2],
}

/// Point masses at constant heights; index 0 is the base (rigid with the
/// wheels), the others move relative to it through the leg joints.
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedModel {
    /// The masses, base first.
    pub masses: Vec<PointMass>,
}

/// The linear CoP map of docs/math.md §4:
/// `d = sum_j position[j] p_j + sum_j acceleration[j] p_j'' + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct CopCoefficients {
    /// Weight of each mass's horizontal position (`m_j / M`), dimensionless.
    pub position: Vec<f64>,
    /// Weight of each mass's horizontal acceleration (`-m_j h_j / (M (-gz))`), s².
    pub acceleration: Vec<f64>,
    /// Constant offset from the slope (`(sum m_j h_j) gxy / (M (-gz))`), m.
    pub offset_m: [f64; 2],
}

impl ReducedModel {
    /// Number of masses.
    pub fn len(&self) -> usize {
        self.masses.len()
    }

    /// Whether the model has no mass (never true for a model built by this crate).
    pub fn is_empty(&self) -> bool {
        self.masses.is_empty()
    }

    /// Total mass `M`, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.masses.iter().map(|m| m.mass_kg).sum()
    }

    /// `S = sum_j m_j h_j`, kg m.
    pub fn sum_mass_height(&self) -> f64 {
        self.masses.iter().map(|m| m.mass_kg * m.height_m).sum()
    }

    /// `sum_j m_j h_j^2`, kg m².
    pub fn sum_mass_height_squared(&self) -> f64 {
        self.masses
            .iter()
            .map(|m| m.mass_kg * m.height_m * m.height_m)
            .sum()
    }

    /// Height of the whole robot's CoM, m.
    pub fn com_height_m(&self) -> f64 {
        self.sum_mass_height() / self.total_mass_kg()
    }

    /// Coefficients of the linear CoP map for gravity `gravity_m_s2` in the ground frame
    /// (`gz < 0`).
    pub fn cop_coefficients(&self, gravity_m_s2: [f64; 3]) -> CopCoefficients {
        let total = self.total_mass_kg();
        let gz = -gravity_m_s2[2];
        let s = self.sum_mass_height();
        CopCoefficients {
            position: self.masses.iter().map(|m| m.mass_kg / total).collect(),
            acceleration: self
                .masses
                .iter()
                .map(|m| -m.mass_kg * m.height_m / (total * gz))
                .collect(),
            offset_m: [
                s * gravity_m_s2[0] / (total * gz),
                s * gravity_m_s2[1] / (total * gz),
            ],
        }
    }

    /// The centre of pressure (docs/math.md §4) for mass positions and
    /// accelerations (ground frame, m and m/s², one per mass) under gravity
    /// `gravity_m_s2` (ground frame). Returns `None` if the slices' lengths differ
    /// from the number of masses or gravity does not push into the ground.
    pub fn cop(
        &self,
        positions_m: &[[f64; 2]],
        accelerations_m_s2: &[[f64; 2]],
        gravity_m_s2: [f64; 3],
    ) -> Option<[f64; 2]> {
        if positions_m.len() != self.len()
            || accelerations_m_s2.len() != self.len()
            || !(gravity_m_s2[2] < 0.0)
        {
            return None;
        }
        let gz = -gravity_m_s2[2];
        let total = self.total_mass_kg();
        let mut d = [0.0; 2];
        for ((m, p), a) in self.masses.iter().zip(positions_m).zip(accelerations_m_s2) {
            for k in 0..2 {
                d[k] += m.mass_kg * gz * p[k] - m.mass_kg * m.height_m * (a[k] - gravity_m_s2[k]);
            }
        }
        Some([d[0] / (total * gz), d[1] / (total * gz)])
    }
}

/// Gravity in the ground frame on an inclined plane: `inclination_rad` is the
/// slope angle, `downhill_heading_rad` the direction (in the ground frame's x-y
/// plane, 0 = +x) in which the ground descends. On flat ground `(0, 0, -g)`.
pub fn gravity_on_slope(g_m_s2: f64, inclination_rad: f64, downhill_heading_rad: f64) -> [f64; 3] {
    let (s, c) = inclination_rad.sin_cos();
    [
        g_m_s2 * s * downhill_heading_rad.cos(),
        g_m_s2 * s * downhill_heading_rad.sin(),
        -g_m_s2 * c,
    ]
}
