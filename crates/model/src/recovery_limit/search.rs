//! The limits: one push, the bisection on the impulse, the closed form, the table.

use super::dynamics::{Plant, Run};
use super::{
    BaseMotion, DirectionLimit, LegShift, PlanarMass, RecoveryLimit, TiltRun, TipAxis, finite, sums,
};
use crate::error::ModelError;

/// The eight push directions of the tables, degrees (0 = +x forward, 45° apart).
pub fn table_directions_deg() -> [f64; 8] {
    [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]
}

/// Start times of the leg shifts tried, s after the reaction delay.
const LEG_STARTS_S: [f64; 5] = [0.0, 0.05, 0.1, 0.2, 0.3];
/// Final shifts tried, as fractions of the reach along `n`.
const LEG_FRACTIONS: [f64; 4] = [-1.0, -0.5, 0.5, 1.0];
/// The robot in one pivot's plane: the masses, the push point's `u_p`, the pivot.
type Planar<'a> = (&'a [PlanarMass], f64, &'a TipAxis);

/// Peak acceleration of a minimum-jerk move of 1 m in 1 s, `10 / sqrt(3)`, m/s².
const MIN_JERK_PEAK: f64 = 5.773502691896258;

impl RecoveryLimit {
    fn run(
        &self,
        (masses, push_u_m, axis): Planar<'_>,
        impulse_n_s: f64,
        motion: BaseMotion,
        leg: Option<LegShift>,
    ) -> TiltRun {
        let s = &self.settings;
        Run {
            plant: Plant {
                masses,
                push_u_m,
                push_height_m: s.push_height_m,
                gravity_m_s2: self.gravity_m_s2,
                total_mass_kg: masses.iter().map(|m| m.mass_kg).sum(),
                rolling_radius_m: s.wheel_rolling_radius_m,
            },
            axis: *axis,
            push_n: impulse_n_s / s.push_duration_s * axis.push_fraction,
            push_e_n: impulse_n_s / s.push_duration_s * axis.push_tangential_fraction,
            push_duration_s: s.push_duration_s,
            motion,
            leg,
            acceleration_limit_m_s2: s.base_acceleration_m_s2,
            reaction_delay_s: s.reaction_delay_s,
            fall_tilt_rad: s.fall_tilt_rad,
            horizon_s: s.horizon_s,
            step_s: s.step_s,
        }
        .integrate()
    }

    /// The leg shifts [`BaseMotion::ExtremeWithLeg`] tries (none if the reach is 0).
    pub fn leg_shifts(&self, axis: &TipAxis) -> Vec<LegShift> {
        if axis.reach_m <= 0.0 {
            return Vec::new();
        }
        let mut out = Vec::with_capacity(LEG_STARTS_S.len() * LEG_FRACTIONS.len());
        for start in LEG_STARTS_S {
            for fraction in LEG_FRACTIONS {
                let shift_m = fraction * axis.reach_m;
                out.push(LegShift {
                    shift_m,
                    start_s: self.settings.reaction_delay_s + start,
                    duration_s: (MIN_JERK_PEAK * shift_m.abs()
                        / self.settings.body_acceleration_m_s2)
                        .sqrt(),
                });
            }
        }
        out
    }

    /// One push towards `direction_deg` of `impulse_n_s`: for
    /// [`BaseMotion::ExtremeWithLeg`] the first recovering run over the leg
    /// shifts (the run without a shift first), otherwise the single run.
    pub fn simulate(
        &self,
        direction_deg: f64,
        impulse_n_s: f64,
        motion: BaseMotion,
    ) -> Result<TiltRun, ModelError> {
        let axis = self.tip_axis(direction_deg)?;
        finite("recovery limit: push impulse (N s)", impulse_n_s)?;
        let (masses, push_u_m) = self.planar(&axis);
        Ok(self.best_run((&masses, push_u_m, &axis), impulse_n_s, motion))
    }

    fn best_run(&self, planar: Planar<'_>, impulse_n_s: f64, motion: BaseMotion) -> TiltRun {
        let first = self.run(planar, impulse_n_s, motion, None);
        if first.recovered || motion != BaseMotion::ExtremeWithLeg {
            return first;
        }
        for leg in self.leg_shifts(planar.2) {
            let r = self.run(planar, impulse_n_s, motion, Some(leg));
            if r.recovered {
                return r;
            }
        }
        first
    }

    /// The largest impulse (N·s) towards `direction_deg` from which `motion`
    /// recovers, by bisection to `impulse_tolerance_n_s` (the lower end of the
    /// final bracket); `max_impulse_n_s` if even that recovers. The weakest
    /// of the [`candidate_axes`](Self::candidate_axes).
    pub fn limit_n_s(&self, direction_deg: f64, motion: BaseMotion) -> Result<f64, ModelError> {
        let axes = self.candidate_axes(direction_deg)?;
        Ok(axes
            .iter()
            .map(|axis| self.axis_limit_n_s(axis, motion))
            .fold(f64::INFINITY, f64::min))
    }

    /// [`limit_n_s`](Self::limit_n_s) about one pivot, N·s.
    pub fn axis_limit_n_s(&self, axis: &TipAxis, motion: BaseMotion) -> f64 {
        let (masses, push_u_m) = self.planar(axis);
        self.bisect(|j| {
            self.best_run((&masses, push_u_m, axis), j, motion)
                .recovered
        })
    }

    fn bisect(&self, recovered: impl Fn(f64) -> bool) -> f64 {
        let (mut lo, mut hi) = (0.0, self.settings.max_impulse_n_s);
        if recovered(hi) {
            return hi;
        }
        while hi - lo > self.settings.impulse_tolerance_n_s {
            let mid = 0.5 * (lo + hi);
            if recovered(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The passive limit (pivot fixed, no motion) from the energy balance of
    /// the module documentation: the linearised push phase in closed form,
    /// then "the kinetic energy reaches the potential energy of the CoM over
    /// the pivot (or at the fall angle)", solved for `J` by bisection, N·s.
    /// The weakest of the [`candidate_axes`](Self::candidate_axes).
    pub fn passive_limit_closed_form(&self, direction_deg: f64) -> Result<f64, ModelError> {
        let axes = self.candidate_axes(direction_deg)?;
        Ok(axes
            .iter()
            .map(|axis| self.axis_passive_limit_closed_form(axis))
            .fold(f64::INFINITY, f64::min))
    }

    /// [`passive_limit_closed_form`](Self::passive_limit_closed_form) about one pivot, N·s.
    pub fn axis_passive_limit_closed_form(&self, axis: &TipAxis) -> f64 {
        let (masses, push_u_m) = self.planar(axis);
        let st = &self.settings;
        let r = st.wheel_rolling_radius_m;
        let (u, s, i, m) = sums(&masses, r);
        let g = self.gravity_m_s2;
        let t = st.push_duration_s;
        let critical = (-u).atan2(s).min(st.fall_tilt_rad);
        let height_energy = |psi: f64| g * (-u * psi.sin() + s * psi.cos());
        // About the contact point below the rolling centre.
        let inertia = |psi: f64| i + 2.0 * r * (-u * psi.sin() + s * psi.cos()) + m * r * r;
        let falls = |j: f64| {
            let f_n = j / t * axis.push_fraction;
            let kappa = (g * u + f_n * st.push_height_m) / inertia(0.0);
            if kappa <= 0.0 {
                return false;
            }
            let lambda = (g * s - f_n * push_u_m) / inertia(0.0);
            let (psi_t, rate_t) = if lambda > 1e-12 {
                let root = lambda.sqrt();
                (
                    kappa * ((root * t).cosh() - 1.0) / lambda,
                    kappa * (root * t).sinh() / root,
                )
            } else {
                (0.5 * kappa * t * t, kappa * t)
            };
            psi_t >= critical
                || 0.5 * inertia(psi_t) * rate_t * rate_t
                    >= height_energy(critical) - height_energy(psi_t)
        };
        self.bisect(|j| !falls(j))
    }

    /// [`direction_limit`](Self::direction_limit) for the eight
    /// [`table_directions_deg`] (serializable, e.g. for a JSON report).
    pub fn table(&self) -> Result<Vec<DirectionLimit>, ModelError> {
        table_directions_deg()
            .into_iter()
            .map(|d| self.direction_limit(d))
            .collect()
    }

    /// Every limit of one direction.
    pub fn direction_limit(&self, direction_deg: f64) -> Result<DirectionLimit, ModelError> {
        Ok(DirectionLimit {
            direction_deg,
            axis: self.tip_axis(direction_deg)?,
            passive_closed_form_n_s: self.passive_limit_closed_form(direction_deg)?,
            passive_n_s: self.limit_n_s(direction_deg, BaseMotion::Held)?,
            base_motion_n_s: self.limit_n_s(direction_deg, BaseMotion::Extreme)?,
            base_and_leg_n_s: self.limit_n_s(direction_deg, BaseMotion::ExtremeWithLeg)?,
        })
    }
}
