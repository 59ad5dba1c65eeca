//! `[supervisor]`: the recovery strategy, tilt detection, dwell times and the
//! impact search.

use serde::{Deserialize, Serialize};

use crate::error::SupervisorError;

/// How a tilt about one edge is handled (docs/math.md §§8 and 9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecoveryStrategy {
    /// No tilt mode at all: the balanced QP runs whatever happens (the
    /// baseline of the comparison; the robot is never told it is on two wheels).
    BalancedOnly,
    /// The thesis's supervisor (seed III.4): the mode machine switches between
    /// separate QPs, and while tilting one tilt-recovery QP per cycle is solved
    /// with the impact sample chosen by the supervisor from the state (the
    /// closed-form earliest soft landing of the linear tilt model under the
    /// recovery limits, or its earliest return, plus
    /// `supervisor_recovery_time_s`, recomputed every cycle), postponed by one
    /// sample (a second QP) when that QP reports it infeasible: the impact
    /// time is not optimised.
    Supervisor,
    /// The unified treatment (seed III.5, docs/math.md §8), exhaustive: the QPs of
    /// every impact sample `k = 1..N` are solved each cycle, in parallel on
    /// `threads` threads, and the cheapest feasible plan is kept (default).
    #[default]
    Unified,
    /// The unified treatment, searched: a few QPs per cycle (the seed's
    /// "solve 3 QPs and converge"): a coarse scan of four samples and the
    /// previous cycle's choice, then a local descent over `k` from the best.
    UnifiedSearch,
}

impl RecoveryStrategy {
    /// Short name (`"balanced_only"`, `"supervisor"`, `"unified"`, `"unified_search"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::BalancedOnly => "balanced_only",
            Self::Supervisor => "supervisor",
            Self::Unified => "unified",
            Self::UnifiedSearch => "unified_search",
        }
    }

    /// Parse a [`name`](Self::name).
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::BalancedOnly,
            Self::Supervisor,
            Self::Unified,
            Self::UnifiedSearch,
        ]
        .into_iter()
        .find(|s| s.name() == name)
    }
}

/// `[supervisor]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisorSettings {
    /// Recovery strategy. Default `"unified"`.
    pub strategy: RecoveryStrategy,
    /// Threads of the exhaustive unified search, the calling thread included
    /// (1: sequential). The plans do not depend on it. Default 2.
    pub threads: usize,
    /// Tilt detection: the observer's tilt angle must exceed this, rad.
    /// Default 0.012 (0.69°; the observer's tilt noise is about 0.1°).
    pub tilt_enter_angle_rad: f64,
    /// Tilt detection: and grow at least this fast, rad/s. Default 0.02.
    pub tilt_enter_rate_rad_s: f64,
    /// Tilt detection: above this angle the tilt is taken whatever its rate,
    /// rad. Default 0.19 (the static tip-over angle, 11°): below it a tilt
    /// that does not grow is not entered (a robot started on a slope with a
    /// flat belief sees a constant "tilt" of the slope's size).
    pub tilt_certain_angle_rad: f64,
    /// Tilt detection: consecutive cycles the condition must hold (same
    /// edge). Default 2.
    pub tilt_confirm_cycles: u32,
    /// Impact detection: the tilt is over when the observer's tilt angle falls
    /// below this, rad. Default 0.005 (0.29°).
    pub landing_angle_rad: f64,
    /// Shortest stay in `Tilting` before an impact is accepted, s. Default 0.05.
    pub min_tilting_dwell_s: f64,
    /// Shortest stay in `Landing` before returning to `Balanced`, s. Default 0.4.
    pub min_landing_dwell_s: f64,
    /// `Landing` ends once the estimated base speed is below this, m/s. Default 0.05.
    pub landing_settle_speed_m_s: f64,
    /// `Landing` ends after this long whatever the speed, s. Default 2.0.
    pub max_landing_duration_s: f64,
    /// Hysteresis: during the first `min_landing_dwell_s` of `Landing`, a new
    /// tilt is taken only above `tilt_enter_angle_rad` times this factor.
    /// Default 1.5.
    pub retilt_angle_factor: f64,
    /// `SafeStop` is entered when the tilt exceeds this (a fall the limits
    /// cannot undo), rad. Default 0.35 (20°; the static tip-over angle is 11–12.5°).
    pub safe_stop_tilt_rad: f64,
    /// `SafeStop` is left for `Balanced` after this long on three wheels,
    /// planning again, with the base below `landing_settle_speed_m_s`, s. Default 1.0.
    pub safe_stop_release_s: f64,
    /// Supervisor strategy: the margin added to the impact time the
    /// supervisor computes from the state each cycle (the earliest soft
    /// landing, or the earliest return of the tilt, of the linear tilt model
    /// under the recovery limits), s. Default 0.1 (one sampling period).
    pub supervisor_recovery_time_s: f64,
    /// A tilt-recovery plan is feasible when the slacks of `psi >= 0` and of
    /// `psi = 0` at the impact stay below this, rad. Default 0.002.
    pub recovery_tolerance_rad: f64,
    /// Base acceleration limit of the tilt-recovery QPs, m/s².
    /// The balanced mode keeps `limits.base_acceleration_m_s2` (NAOqi's
    /// locomotion setting, 0.55), a comfort limit far below what the wheels
    /// can do: two wheels of 3.25 N m at 0.07 m radius push 93 N, 3.2 m/s² for
    /// 28.7 kg. Default 2.0.
    pub recovery_base_acceleration_m_s2: f64,
    /// Base jerk limit of the tilt-recovery QPs, m/s³. Default 40.
    pub recovery_base_jerk_m_s3: f64,
    /// The impact search keeps the previous cycle's impact sample unless
    /// another feasible one is cheaper by this fraction of its objective
    /// (against chattering between nearly equal plans). Default 0.05.
    pub impact_switch_margin: f64,
    /// Never worse: the tilt-recovery plan is used only when its predicted
    /// outcome on the tilt model beats the balanced plan's by more than this
    /// (both landing: a smaller impact rate, rad/s; neither landing within
    /// the horizon: a smaller divergent tilt `psi + psi'/omega`, rad; both
    /// falling: a later fall, s; or a better class: landing beats still
    /// tilted beats falling). Default 0.01.
    pub recovery_better_margin: f64,
    /// While tilting, the base's lean direction must be within this angle
    /// of the mode's edge normal for the tilt-recovery plan to be used;
    /// further off, the robot rocks over one wheel (a vertex of the
    /// triangle, where the one-edge tilt model does not hold) and the
    /// balanced plan is used, rad. Default 0.35 (20°; over the back wheel
    /// alone the lean is 59° off both rear edges' normals).
    pub edge_lean_tolerance_rad: f64,
    /// The lean direction is judged against the edge only for leans above
    /// this, rad (below it the direction is the estimate's noise and a
    /// slope's residue). Default 0.035 (2°).
    pub edge_lean_min_rad: f64,
    /// Hard time budget of a tilting cycle (observer, impact search,
    /// actuation), µs: the search starts no candidate it expects to finish
    /// after it and keeps the best plan found so far (measured by the clock
    /// the runtime injects; without one the search is never cut). Default
    /// 2000 (2 ms at N = 16 on one core).
    pub tilting_budget_us: f64,
    /// How long the tilt-recovery plan assumes the external disturbance
    /// found in the tilt's motion (a push still acting when the tilt is
    /// confirmed) keeps acting: it enters the tilt model's constant term
    /// decaying as `exp(-t / this)`, s; 0 switches it off. Default 0.1
    /// (a push's remaining part is unknown: the tilt is confirmed about
    /// 50 ms before a 0.15 s push ends, and the estimate lags it by its
    /// filter; 0.1 s recovered the most of the nominal push ladder,
    /// docs/supervisor.md "A push still acting").
    pub tilt_disturbance_persistence_s: f64,
    /// Time constant of the low-pass on the disturbance's estimate (the
    /// residual of the measured tilt acceleration against the tilt model's
    /// for the estimated motion), s. Default 0.02 (two control periods: the
    /// gyroscope's noise, differentiated, is cut to a few tenths of a
    /// rad/s² while a push's 5-15 rad/s² is followed within 20 ms).
    pub tilt_disturbance_filter_s: f64,
    /// Exhaustive unified search: when no impact sample's plan is feasible,
    /// take the last sample's (the plan that brings the tilt down as far as
    /// it can at the horizon's end, a late landing) instead of the one of
    /// least violation (in radians the earliest sample's, whose plan pulls
    /// the tilt down for one sample only, by leaning the body into it).
    /// Default true (the forward reach 12.5 -> 13 N·s, docs/supervisor.md).
    pub infeasible_latest_impact: bool,
    /// Jerk bound of the upper body in the tilt-recovery QPs, m/s³
    /// (`limits.body_jerk_m_s3` there): the knee cannot kick the body
    /// forward and back within a sample, which the unbounded plans did to
    /// pull the tilt down for an instant. 0: unbounded. Default 40.
    pub recovery_body_jerk_m_s3: f64,
}

impl Default for SupervisorSettings {
    fn default() -> Self {
        Self {
            strategy: RecoveryStrategy::Unified,
            threads: 2,
            tilt_enter_angle_rad: 0.012,
            tilt_enter_rate_rad_s: 0.02,
            tilt_certain_angle_rad: 0.19,
            tilt_confirm_cycles: 2,
            landing_angle_rad: 0.005,
            min_tilting_dwell_s: 0.05,
            min_landing_dwell_s: 0.4,
            landing_settle_speed_m_s: 0.05,
            max_landing_duration_s: 2.0,
            retilt_angle_factor: 1.5,
            safe_stop_tilt_rad: 0.35,
            safe_stop_release_s: 1.0,
            supervisor_recovery_time_s: 0.1,
            recovery_tolerance_rad: 0.002,
            recovery_base_acceleration_m_s2: 2.0,
            recovery_base_jerk_m_s3: 40.0,
            impact_switch_margin: 0.05,
            recovery_better_margin: 0.01,
            edge_lean_tolerance_rad: 0.35,
            edge_lean_min_rad: 0.035,
            tilting_budget_us: 2000.0,
            tilt_disturbance_persistence_s: 0.1,
            tilt_disturbance_filter_s: 0.02,
            infeasible_latest_impact: true,
            recovery_body_jerk_m_s3: 40.0,
        }
    }
}

impl SupervisorSettings {
    /// The MPC settings of the tilt-recovery QPs:
    /// `base` with the recovery acceleration and jerk limits and the upper body's
    /// jerk bound.
    pub fn recovery_config(
        &self,
        base: &omnimpc_qp_formulation::MpcSettings,
    ) -> omnimpc_qp_formulation::MpcSettings {
        let mut config = base.clone();
        config.limits.base_acceleration_m_s2 = self.recovery_base_acceleration_m_s2;
        config.limits.base_jerk_m_s3 = self.recovery_base_jerk_m_s3;
        config.limits.body_jerk_m_s3 = self.recovery_body_jerk_m_s3;
        config
    }

    /// Check ranges; the error names the key.
    pub fn validate(&self) -> Result<(), SupervisorError> {
        let positive: [(&'static str, f64); 15] = [
            ("tilt_disturbance_filter_s", self.tilt_disturbance_filter_s),
            ("edge_lean_tolerance_rad", self.edge_lean_tolerance_rad),
            ("edge_lean_min_rad", self.edge_lean_min_rad),
            ("tilting_budget_us", self.tilting_budget_us),
            (
                "recovery_base_acceleration_m_s2",
                self.recovery_base_acceleration_m_s2,
            ),
            ("recovery_base_jerk_m_s3", self.recovery_base_jerk_m_s3),
            ("tilt_enter_angle_rad", self.tilt_enter_angle_rad),
            ("tilt_certain_angle_rad", self.tilt_certain_angle_rad),
            ("landing_angle_rad", self.landing_angle_rad),
            ("landing_settle_speed_m_s", self.landing_settle_speed_m_s),
            ("max_landing_duration_s", self.max_landing_duration_s),
            ("safe_stop_tilt_rad", self.safe_stop_tilt_rad),
            ("safe_stop_release_s", self.safe_stop_release_s),
            (
                "supervisor_recovery_time_s",
                self.supervisor_recovery_time_s,
            ),
            ("recovery_tolerance_rad", self.recovery_tolerance_rad),
        ];
        for (key, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SupervisorError::Setting {
                    key,
                    problem: format!("{v} must be finite and > 0"),
                });
            }
        }
        let non_negative: [(&'static str, f64); 7] = [
            (
                "tilt_disturbance_persistence_s",
                self.tilt_disturbance_persistence_s,
            ),
            ("recovery_body_jerk_m_s3", self.recovery_body_jerk_m_s3),
            ("impact_switch_margin", self.impact_switch_margin),
            ("recovery_better_margin", self.recovery_better_margin),
            ("tilt_enter_rate_rad_s", self.tilt_enter_rate_rad_s),
            ("min_tilting_dwell_s", self.min_tilting_dwell_s),
            ("min_landing_dwell_s", self.min_landing_dwell_s),
        ];
        for (key, v) in non_negative {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SupervisorError::Setting {
                    key,
                    problem: format!("{v} must be finite and >= 0"),
                });
            }
        }
        let order = |key: &'static str, ok: bool, problem: String| {
            if ok {
                Ok(())
            } else {
                Err(SupervisorError::Setting { key, problem })
            }
        };
        order(
            "landing_angle_rad",
            self.landing_angle_rad < self.tilt_enter_angle_rad,
            format!(
                "{} must be below tilt_enter_angle_rad ({}): the hysteresis band",
                self.landing_angle_rad, self.tilt_enter_angle_rad
            ),
        )?;
        order(
            "tilt_certain_angle_rad",
            self.tilt_certain_angle_rad >= self.tilt_enter_angle_rad,
            format!(
                "{} must be at least tilt_enter_angle_rad ({})",
                self.tilt_certain_angle_rad, self.tilt_enter_angle_rad
            ),
        )?;
        order(
            "safe_stop_tilt_rad",
            self.safe_stop_tilt_rad > self.tilt_certain_angle_rad,
            format!(
                "{} must exceed tilt_certain_angle_rad ({})",
                self.safe_stop_tilt_rad, self.tilt_certain_angle_rad
            ),
        )?;
        order(
            "max_landing_duration_s",
            self.max_landing_duration_s >= self.min_landing_dwell_s,
            format!(
                "{} must be at least min_landing_dwell_s ({})",
                self.max_landing_duration_s, self.min_landing_dwell_s
            ),
        )?;
        order(
            "retilt_angle_factor",
            self.retilt_angle_factor >= 1.0 && self.retilt_angle_factor.is_finite(),
            format!("{} must be finite and >= 1", self.retilt_angle_factor),
        )?;
        order(
            "tilt_confirm_cycles",
            (1..=100).contains(&self.tilt_confirm_cycles),
            format!("{} must be within 1..=100", self.tilt_confirm_cycles),
        )?;
        order(
            "threads",
            (1..=64).contains(&self.threads),
            format!("{} must be within 1..=64", self.threads),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_names_round_trip() {
        SupervisorSettings::default().validate().unwrap();
        for s in [
            RecoveryStrategy::BalancedOnly,
            RecoveryStrategy::Supervisor,
            RecoveryStrategy::Unified,
            RecoveryStrategy::UnifiedSearch,
        ] {
            assert_eq!(RecoveryStrategy::from_name(s.name()), Some(s));
        }
        assert_eq!(RecoveryStrategy::from_name("magic"), None);
    }

    type Spoil = fn(&mut SupervisorSettings);

    #[test]
    fn bad_values_name_their_key() {
        let cases: [(&str, Spoil); 5] = [
            ("tilt_enter_angle_rad", |s| s.tilt_enter_angle_rad = -1.0),
            ("landing_angle_rad", |s| s.landing_angle_rad = 0.02),
            ("threads", |s| s.threads = 0),
            ("min_landing_dwell_s", |s| s.min_landing_dwell_s = f64::NAN),
            ("retilt_angle_factor", |s| s.retilt_angle_factor = 0.5),
        ];
        for (key, spoil) in cases {
            let mut s = SupervisorSettings::default();
            spoil(&mut s);
            let e = s.validate().unwrap_err();
            assert!(
                matches!(&e, SupervisorError::Setting { key: k, .. } if *k == key),
                "{key}: {e}"
            );
            assert!(e.to_string().contains(key), "{e}");
        }
    }
}
