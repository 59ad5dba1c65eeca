//! Prediction-correction of one coordinate of one mass: the jerk-controlled
//! model's prediction corrected by a measurement with partial feedback.

use omnimpc_predictive_model::JerkIntegrator;

/// Correction gains of one coordinate's `(position, velocity, acceleration)`
/// state, derived from the partial-feedback factor `alpha` of its measured
/// quantity.
///
/// The gains are those of a critically damped fading-memory filter: the
/// estimation error of the unforced model decays with every eigenvalue at
/// `theta`, where
///
/// - position measured (upper body): `alpha = 1 - theta^3`, and the velocity and
///   acceleration gains (applied to the position innovation divided by `dt` and
///   `dt^2`) are `beta = 1.5 (1 - theta)^2 (1 + theta)`, `gamma = (1 - theta)^3`;
/// - velocity measured (base): `alpha = 1 - theta^2`, and the acceleration gain
///   (applied to the velocity innovation divided by `dt`) is `beta = (1 - theta)^2`.
///
/// So `alpha = 1` is a dead-beat observer (the measurement is taken as is and
/// the derivatives follow within 3 or 2 cycles) and smaller `alpha` trades
/// reactivity for noise rejection; a constant jerk error leaves a bounded
/// estimation error, not a drift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackGains {
    /// Gain of the measured quantity (the partial-feedback `alpha`), dimensionless.
    pub measured: f64,
    /// Gain of the first unmeasured derivative, dimensionless (scaled by `1/dt`).
    pub first_derivative: f64,
    /// Gain of the second unmeasured derivative, dimensionless (scaled by `1/dt^2`); 0
    /// when only one derivative is unmeasured.
    pub second_derivative: f64,
}

impl FeedbackGains {
    /// Gains when the position is measured (the upper body through the leg encoders).
    pub fn position_measured(alpha: f64) -> Self {
        let theta = (1.0 - alpha).max(0.0).cbrt();
        let one_minus = 1.0 - theta;
        Self {
            measured: alpha,
            first_derivative: 1.5 * one_minus * one_minus * (1.0 + theta),
            second_derivative: one_minus * one_minus * one_minus,
        }
    }

    /// The same gains with the acceleration correction (the derivative gain of a
    /// velocity-measured filter) scaled by `share` in [0, 1].
    pub fn with_acceleration_share(mut self, share: f64) -> Self {
        self.first_derivative *= share;
        self
    }

    /// Gains when the velocity is measured (the base through the wheel odometry).
    pub fn velocity_measured(alpha: f64) -> Self {
        let theta = (1.0 - alpha).max(0.0).sqrt();
        let one_minus = 1.0 - theta;
        Self {
            measured: alpha,
            first_derivative: one_minus * one_minus,
            second_derivative: 0.0,
        }
    }
}

/// Predict one coordinate's `(position, velocity, acceleration)` over the
/// integrator's period under `jerk_m_s3`.
pub(crate) fn predict(integrator: &JerkIntegrator, state: [f64; 3], jerk_m_s3: f64) -> [f64; 3] {
    integrator.step(state, jerk_m_s3)
}

/// Correct a predicted state with a measured position.
pub(crate) fn correct_position(
    state: [f64; 3],
    measured_m: f64,
    gains: &FeedbackGains,
    dt_s: f64,
) -> [f64; 3] {
    let innovation = measured_m - state[0];
    [
        state[0] + gains.measured * innovation,
        state[1] + gains.first_derivative * innovation / dt_s,
        state[2] + gains.second_derivative * innovation / (dt_s * dt_s),
    ]
}

/// Correct a predicted state with a measured position (own factor, no cross
/// gains) and a measured velocity (velocity and acceleration gains).
pub(crate) fn correct_position_velocity(
    state: [f64; 3],
    measured_position_m: f64,
    position_alpha: f64,
    measured_velocity_m_s: f64,
    gains: &FeedbackGains,
    dt_s: f64,
) -> [f64; 3] {
    let velocity_innovation = measured_velocity_m_s - state[1];
    [
        state[0] + position_alpha * (measured_position_m - state[0]),
        state[1] + gains.measured * velocity_innovation,
        state[2] + gains.first_derivative * velocity_innovation / dt_s,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spectral radius of the error dynamics `(I - K H) A` by power iteration on
    /// a few random-ish starts: all eigenvalues are `theta`, so the error must
    /// shrink like `theta^k` (times a polynomial in `k` for the repeated root).
    fn error_after(gains: &FeedbackGains, position_measured: bool, steps: usize) -> f64 {
        let dt = 0.01;
        let integrator = JerkIntegrator::new(dt);
        let mut e = [1e-3, 2e-2, 0.3];
        for _ in 0..steps {
            let p = predict(&integrator, e, 0.0);
            e = if position_measured {
                correct_position(p, 0.0, gains, dt)
            } else {
                correct_position_velocity(p, 0.0, 1.0, 0.0, gains, dt)
            };
        }
        e[1].abs() + e[2].abs() * dt
    }

    #[test]
    fn alpha_one_is_dead_beat() {
        assert!(error_after(&FeedbackGains::position_measured(1.0), true, 3) < 1e-12);
        assert!(error_after(&FeedbackGains::velocity_measured(1.0), false, 2) < 1e-12);
    }

    #[test]
    fn gains_are_critically_damped_at_theta() {
        // alpha = 0.5: theta = 0.5^(1/3) resp. 0.5^(1/2); the error after k steps
        // is bounded by C k^2 theta^k.
        for (gains, pm, theta) in [
            (FeedbackGains::position_measured(0.5), true, 0.5f64.cbrt()),
            (FeedbackGains::velocity_measured(0.5), false, 0.5f64.sqrt()),
        ] {
            let e100 = error_after(&gains, pm, 100);
            let e200 = error_after(&gains, pm, 200);
            assert!(e100 < 1e-6, "{e100}");
            // ratio of decay over 100 steps close to theta^100 (polynomial factor <= 4).
            let ratio = e200 / e100;
            let expected = theta.powi(100);
            assert!(
                ratio < 4.5 * expected && ratio > 0.5 * expected,
                "{ratio} vs {expected}"
            );
        }
    }

    #[test]
    fn known_gain_values() {
        let g = FeedbackGains::velocity_measured(0.5);
        assert!((g.first_derivative - (2.0 - 0.5 - 2.0 * 0.5f64.sqrt())).abs() < 1e-12);
        let g = FeedbackGains::position_measured(1.0);
        assert_eq!(
            (g.measured, g.first_derivative, g.second_derivative),
            (1.0, 1.5, 1.0)
        );
    }
}
