//! The jerk-controlled triple integrator of one coordinate (docs/math.md §6.1):
//! state `(position, velocity, acceleration)`, input piecewise-constant jerk.

/// Exact discretization of the triple integrator over a period `dt`:
/// `x_{k+1} = A x_k + B u_k` with
/// `A = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]`, `B = [dt³/6, dt²/2, dt]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JerkIntegrator {
    /// Period, s.
    pub dt_s: f64,
    /// State transition `A` (row-major).
    pub a: [[f64; 3]; 3],
    /// Input map `B`.
    pub b: [f64; 3],
}

impl JerkIntegrator {
    /// The discretization for period `dt_s` (s).
    pub fn new(dt_s: f64) -> Self {
        let dt2 = dt_s * dt_s;
        Self {
            dt_s,
            a: [[1.0, dt_s, dt2 / 2.0], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]],
            b: [dt2 * dt_s / 6.0, dt2 / 2.0, dt_s],
        }
    }

    /// One step from `state` (position m, velocity m/s, acceleration m/s²) under `jerk_m_s3`.
    pub fn step(&self, state: [f64; 3], jerk_m_s3: f64) -> [f64; 3] {
        let a = &self.a;
        [
            a[0][0] * state[0] + a[0][1] * state[1] + a[0][2] * state[2] + self.b[0] * jerk_m_s3,
            a[1][1] * state[1] + a[1][2] * state[2] + self.b[1] * jerk_m_s3,
            state[2] + self.b[2] * jerk_m_s3,
        ]
    }
}

/// Horizontal position, velocity and acceleration of one point mass (x, y),
/// in the frame of whoever holds it (the world/odometry frame of the ground
/// plane for the observer and the MPC). Shared by the observer's estimate and
/// the MPC's state and plan.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MassState {
    /// Position (x, y), m.
    pub position_m: [f64; 2],
    /// Velocity (x, y), m/s.
    pub velocity_m_s: [f64; 2],
    /// Acceleration (x, y), m/s².
    pub acceleration_m_s2: [f64; 2],
}

/// Integrate `state` (position, velocity, acceleration) over `dt_s` under a constant jerk.
pub fn integrate_jerk(state: [f64; 3], jerk_m_s3: f64, dt_s: f64) -> [f64; 3] {
    JerkIntegrator::new(dt_s).step(state, jerk_m_s3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_matches_the_cubic_polynomial() {
        let (p, v, a, j, t) = (0.3, -0.2, 0.7, 1.9, 0.037);
        let x = integrate_jerk([p, v, a], j, t);
        assert!((x[0] - (p + v * t + a * t * t / 2.0 + j * t * t * t / 6.0)).abs() < 1e-15);
        assert!((x[1] - (v + a * t + j * t * t / 2.0)).abs() < 1e-15);
        assert!((x[2] - (a + j * t)).abs() < 1e-15);
    }
}
