//! The external disturbance acting on the tilt (docs/supervisor.md, "A push
//! still acting"): the tilt is usually confirmed while the push that caused
//! it is still on, and the tilt model alone would plan for a tilt that is no
//! longer driven. The disturbance is estimated as the residual of the
//! measured tilt acceleration (the observer's tilt rate, differenced over
//! the frame interval) against the linear tilt model's `psi''` for the
//! estimated motion, low-passed; the tilt-recovery plan then assumes it
//! decays with the persistence time constant.

use omnimpc_qp_formulation::{MpcState, TiltDisturbance};
use omnimpc_supervisor::TiltObservation;

use crate::tilt_decision::TiltPredictor;

/// Longest frame interval over which the tilt rate is differenced, s: over
/// a longer gap the estimate restarts.
const MAX_INTERVAL_S: f64 = 0.1;

/// The filtered residual of the tilt's acceleration, per episode of one edge.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DisturbanceEstimator {
    persistence_s: f64,
    filter_s: f64,
    /// The last observation: lifted wheel (driver index), angle, rate, time (ns).
    previous: Option<(usize, f64, f64, u64)>,
    /// The filtered residual, rad/s².
    filtered_rad_s2: f64,
}

impl DisturbanceEstimator {
    /// With the supervisor's `tilt_disturbance_persistence_s` (0: off) and
    /// `tilt_disturbance_filter_s`.
    pub fn new(persistence_s: f64, filter_s: f64) -> Self {
        Self {
            persistence_s,
            filter_s,
            previous: None,
            filtered_rad_s2: 0.0,
        }
    }

    /// Forget the episode.
    pub fn reset(&mut self) {
        self.previous = None;
        self.filtered_rad_s2 = 0.0;
    }

    /// Update with this cycle's tilt observation (`None`: on three wheels)
    /// at `time_ns`, the MPC's initial state `state` (masses, yaw, gravity)
    /// and the tilt models of `predictor`; the disturbance the plan assumes.
    /// Only a residual tilting further counts (the push drives the tilt
    /// away from the support; the other sign is the model's own error, which
    /// the replanning absorbs). Allocates nothing.
    pub fn update(
        &mut self,
        tilt: Option<TiltObservation>,
        time_ns: u64,
        state: &MpcState,
        predictor: &TiltPredictor,
    ) -> TiltDisturbance {
        let off = TiltDisturbance {
            acceleration_rad_s2: 0.0,
            persistence_s: self.persistence_s,
        };
        let Some(t) = tilt.filter(|_| self.persistence_s > 0.0) else {
            self.reset();
            return off;
        };
        let wheel = t.lifted_wheel.index();
        let current = (wheel, t.angle_rad.max(0.0), t.rate_rad_s, time_ns);
        let previous = self.previous.replace(current);
        let Some((previous_wheel, previous_angle, previous_rate, previous_ns)) =
            previous.filter(|p| p.0 == wheel && time_ns > p.3)
        else {
            self.filtered_rad_s2 = 0.0;
            return off;
        };
        let dt = (time_ns - previous_ns) as f64 * 1e-9;
        let mid_angle = 0.5 * (previous_angle + current.1);
        let model = predictor.tilt_acceleration(previous_wheel, state, mid_angle);
        let residual = model.map(|m| (t.rate_rad_s - previous_rate) / dt - m);
        match residual.filter(|r| r.is_finite() && dt <= MAX_INTERVAL_S) {
            Some(r) => {
                let k = 1.0 - (-dt / self.filter_s).exp();
                self.filtered_rad_s2 += k * (r - self.filtered_rad_s2);
            }
            None => self.filtered_rad_s2 = 0.0,
        }
        TiltDisturbance {
            acceleration_rad_s2: self.filtered_rad_s2.max(0.0),
            ..off
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_model::{RobotModel, WheelId};

    fn observation(angle_rad: f64, rate_rad_s: f64) -> Option<TiltObservation> {
        Some(TiltObservation {
            lifted_wheel: WheelId::from_index(2).unwrap(),
            angle_rad,
            rate_rad_s,
        })
    }

    /// A tilt driven by the model plus a known extra acceleration: the
    /// estimate converges to the extra part; without it, to zero.
    #[test]
    fn finds_the_extra_acceleration_and_only_it() {
        let model = RobotModel::pepper().unwrap();
        let predictor = TiltPredictor::new(&model).unwrap();
        let state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        for extra in [0.0, 6.0] {
            let mut estimator = DisturbanceEstimator::new(0.05, 0.02);
            let (mut psi, mut rate, dt) = (0.01, 0.3, 0.01);
            let mut found = TiltDisturbance::default();
            for k in 0..10 {
                found =
                    estimator.update(observation(psi, rate), k * 10_000_000, &state, &predictor);
                // one Euler step of the model's psi'' plus the extra
                let next_psi = psi + rate * dt;
                let accel = predictor
                    .tilt_acceleration(2, &state, 0.5 * (psi + next_psi))
                    .unwrap()
                    + extra;
                psi = next_psi;
                rate += accel * dt;
            }
            assert!(
                (found.acceleration_rad_s2 - extra).abs() < 0.05 * extra + 1e-6,
                "extra {extra}: found {found:?}"
            );
            assert_eq!(found.persistence_s, 0.05);
        }
    }

    #[test]
    fn off_without_a_tilt_or_a_persistence() {
        let model = RobotModel::pepper().unwrap();
        let predictor = TiltPredictor::new(&model).unwrap();
        let state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        let mut off = DisturbanceEstimator::new(0.0, 0.02);
        let mut on = DisturbanceEstimator::new(0.05, 0.02);
        for k in 0..5u64 {
            let tilt = observation(0.02, 0.5 * k as f64);
            let a = off.update(tilt, k * 10_000_000, &state, &predictor);
            assert!(!a.acts());
            let b = on.update(tilt, k * 10_000_000, &state, &predictor);
            assert_eq!(b.acts(), k >= 1, "cycle {k}: {b:?}");
        }
        // back on three wheels: nothing left
        let c = on.update(None, 60_000_000, &state, &predictor);
        assert!(!c.acts());
    }
}
