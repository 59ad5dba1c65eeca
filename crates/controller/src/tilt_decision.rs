//! Tilt recovery that never makes things worse (docs/supervisor.md, "Used
//! or declined"): while tilting, the balanced plan and the tilt-recovery plan
//! are both played on the linear tilt model of docs/math.md §5 from the
//! estimated tilt, and the recovery plan is used only when its predicted
//! outcome is strictly better.

use omnimpc_model::{RobotModel, TiltModel};
use omnimpc_qp_formulation::{MpcState, Plan};
use serde::{Deserialize, Serialize};

/// Whether this cycle's tilt-recovery plan was used, and why (diagnostics
/// `recovery_decision`; the C ABI's `recovery_decision` code in parentheses).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecoveryDecision {
    /// No tilt recovery was planned this cycle (not tilting, or the strategy
    /// is `balanced_only`) (0).
    #[default]
    NotTilting,
    /// The recovery plan predicts a better outcome than the balanced plan
    /// and is used (1).
    Used,
    /// The recovery plan does not predict a better outcome than the balanced
    /// plan: the balanced plan is used (2).
    DeclinedNoBetter,
    /// The recovery plan is infeasible (its CoP would leave the edge and rock
    /// the robot over a wheel, or no impact sample lands within the horizon)
    /// and predicts no better outcome: the balanced plan is used (3).
    DeclinedInfeasible,
    /// The balanced QP failed this cycle: the recovery plan is used (4).
    UsedNoBalancedPlan,
    /// The base does not lean across the mode's edge: its lean direction
    /// is off the edge's normal by more than
    /// `supervisor.edge_lean_tolerance_rad`, so the robot rocks over one
    /// wheel (a vertex of the support triangle), outside the one-edge tilt
    /// model. The balanced plan is used, with the three-wheel actuation (5).
    DeclinedOffEdge,
}

impl RecoveryDecision {
    /// Every decision, in the order of their codes.
    pub const ALL: [Self; 6] = [
        Self::NotTilting,
        Self::Used,
        Self::DeclinedNoBetter,
        Self::DeclinedInfeasible,
        Self::UsedNoBalancedPlan,
        Self::DeclinedOffEdge,
    ];

    /// The small integer code of the C ABI (in the variants' documentation).
    pub fn code(&self) -> u32 {
        match self {
            Self::NotTilting => 0,
            Self::Used => 1,
            Self::DeclinedNoBetter => 2,
            Self::DeclinedInfeasible => 3,
            Self::UsedNoBalancedPlan => 4,
            Self::DeclinedOffEdge => 5,
        }
    }

    /// Its name as the diagnostics write it (`"not_tilting"`, `"used"`,
    /// `"declined_no_better"`, `"declined_infeasible"`, `"used_no_balanced_plan"`,
    /// `"declined_off_edge"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::NotTilting => "not_tilting",
            Self::Used => "used",
            Self::DeclinedNoBetter => "declined_no_better",
            Self::DeclinedInfeasible => "declined_infeasible",
            Self::UsedNoBalancedPlan => "used_no_balanced_plan",
            Self::DeclinedOffEdge => "declined_off_edge",
        }
    }

    /// Whether the recovery plan was used.
    pub fn used(&self) -> bool {
        matches!(self, Self::Used | Self::UsedNoBalancedPlan)
    }
}

/// What a plan's motion does to the tilt on the linear tilt model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum TiltOutcome {
    /// The tilt returns to 0 within the horizon, with this rate, rad/s.
    Lands { rate_rad_s: f64 },
    /// Still tilted at the end of the horizon, with this divergent component
    /// `psi + psi' / omega`, rad (negative: coming back).
    Tilted { divergent_rad: f64 },
    /// The tilt passes the static tip-over angle within the horizon, this
    /// long from now, s.
    Falls { after_s: f64 },
}

impl TiltOutcome {
    /// Ordering key: landing by impact rate, then still tilted by the
    /// divergent component, then falling, the later the better.
    fn key(&self) -> (u8, f64) {
        match *self {
            Self::Lands { rate_rad_s } => (0, rate_rad_s.abs()),
            Self::Tilted { divergent_rad } => (1, divergent_rad),
            Self::Falls { after_s } => (2, -after_s),
        }
    }

    /// Strictly better than `other` by more than `margin` (in the key's
    /// unit: rad/s, rad, or s for two falls) within the same class.
    pub fn better_than(&self, other: &Self, margin: f64) -> bool {
        let (a, b) = (self.key(), other.key());
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1 - margin)
    }
}

/// The three edges' tilt models (flat ground) and their tip-over angles.
pub(crate) struct TiltPredictor {
    models: Vec<TiltModel>,
    /// `S = sum_j m_j h_j`, kg m (the slope's moment, `S g_n / I_e`).
    sum_mass_height: f64,
    tip_angle_rad: [f64; 3],
    /// Integration steps per sampling period.
    substeps: usize,
}

/// A mass state at one instant of a plan: positions and accelerations of
/// base and upper body (ground frame) and the yaw.
#[derive(Clone, Copy)]
struct Instant {
    position_m: [[f64; 2]; 2],
    acceleration_m_s2: [[f64; 2]; 2],
    yaw_rad: f64,
}

impl Instant {
    /// `psi''` on `model` at tilt `psi`: the offsets and accelerations turned
    /// into the base's yaw frame, where the edge's normal is given.
    fn tilt_acceleration(&self, model: &TiltModel, psi: f64) -> f64 {
        let (s, c) = self.yaw_rad.sin_cos();
        let local = |v: [f64; 2]| [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
        let b = self.position_m[0];
        let offsets = [
            [0.0; 2],
            local([self.position_m[1][0] - b[0], self.position_m[1][1] - b[1]]),
        ];
        let accelerations = [
            local(self.acceleration_m_s2[0]),
            local(self.acceleration_m_s2[1]),
        ];
        model.tilt_acceleration(psi, &offsets, &accelerations)
    }

    fn lerp(a: &Self, b: &Self, f: f64) -> Self {
        let mix = |x: [f64; 2], y: [f64; 2]| [x[0] + f * (y[0] - x[0]), x[1] + f * (y[1] - x[1])];
        Self {
            position_m: [
                mix(a.position_m[0], b.position_m[0]),
                mix(a.position_m[1], b.position_m[1]),
            ],
            acceleration_m_s2: [
                mix(a.acceleration_m_s2[0], b.acceleration_m_s2[0]),
                mix(a.acceleration_m_s2[1], b.acceleration_m_s2[1]),
            ],
            yaw_rad: a.yaw_rad + f * (b.yaw_rad - a.yaw_rad),
        }
    }
}

impl TiltPredictor {
    /// For `model` (two masses); `None` if an edge has no tilt model.
    pub fn new(model: &RobotModel) -> Option<Self> {
        let offsets = model.reference_offsets_m();
        let mut models = Vec::with_capacity(3);
        let mut tip_angle_rad = [0.0; 3];
        for (wheel, tip) in tip_angle_rad.iter_mut().enumerate() {
            let tilt = model.tilt_model(wheel, model.flat_gravity())?;
            *tip = TiltModel::static_tip_angle_rad(&model.reduced, &tilt.edge, &offsets);
            models.push(tilt);
        }
        Some(Self {
            models,
            sum_mass_height: model.reduced.sum_mass_height(),
            tip_angle_rad,
            substeps: 20,
        })
    }

    /// Whether the lean vector `lean_rad` (base frame, rad) is off the normal
    /// of the edge lifting `lifted_wheel` by more than `tolerance_rad`
    /// (leans below `min_lean_rad` are not judged).
    pub fn off_edge(
        &self,
        lifted_wheel: usize,
        lean_rad: [f64; 2],
        min_lean_rad: f64,
        tolerance_rad: f64,
    ) -> bool {
        let Some(model) = self.models.get(lifted_wheel) else {
            return false;
        };
        let size = (lean_rad[0] * lean_rad[0] + lean_rad[1] * lean_rad[1]).sqrt();
        if !(size > min_lean_rad) {
            return false;
        }
        let n = model.edge.normal;
        let cos = (n[0] * lean_rad[0] + n[1] * lean_rad[1]) / size;
        cos < tolerance_rad.cos()
    }

    /// The models are built for flat ground: the slope's moment `S g_n /
    /// I_e` on `model` for `state`'s gravity (turned into the base's yaw
    /// frame), rad/s².
    fn slope_term(&self, model: &TiltModel, state: &MpcState) -> f64 {
        let (sy, cy) = state.yaw_rad.sin_cos();
        let g = state.gravity_m_s2;
        let g_local = [cy * g[0] + sy * g[1], -sy * g[0] + cy * g[1]];
        let n = model.edge.normal;
        self.sum_mass_height * (n[0] * g_local[0] + n[1] * g_local[1]) / model.inertia_kg_m2
    }

    /// `psi''` the linear tilt model gives about the edge lifting
    /// `lifted_wheel` at tilt `psi_rad` for `state`'s masses (positions,
    /// accelerations), yaw and gravity, rad/s² (`None`: no such edge, or
    /// not two masses).
    pub fn tilt_acceleration(
        &self,
        lifted_wheel: usize,
        state: &MpcState,
        psi_rad: f64,
    ) -> Option<f64> {
        let model = self.models.get(lifted_wheel)?;
        let (base, upper) = (state.masses.first()?, state.masses.get(1)?);
        let now = Instant {
            position_m: [base.position_m, upper.position_m],
            acceleration_m_s2: [base.acceleration_m_s2, upper.acceleration_m_s2],
            yaw_rad: state.yaw_rad,
        };
        Some(now.tilt_acceleration(model, psi_rad) + self.slope_term(model, state))
    }

    /// The outcome of `plan`'s motion from `state` (whose tilt names the
    /// edge and gives the initial angle and rate) on the linear tilt model,
    /// over the plan's samples up to `until_s`: the masses' positions and
    /// accelerations interpolated linearly between the samples, `psi'' =
    /// omega^2 psi + u` integrated exactly over each substep with `u` held.
    /// Allocates nothing.
    pub fn outcome(&self, state: &MpcState, plan: &Plan, until_s: f64) -> TiltOutcome {
        let Some(tilt) = state.tilt else {
            return TiltOutcome::Tilted { divergent_rad: 0.0 };
        };
        let Some(model) = self.models.get(tilt.lifted_wheel) else {
            return TiltOutcome::Tilted { divergent_rad: 0.0 };
        };
        let tip = self.tip_angle_rad[tilt.lifted_wheel.min(2)];
        let omega = model.omega_rad_s();
        let at = |masses: &[omnimpc_qp_formulation::MassState], yaw_rad: f64| Instant {
            position_m: [masses[0].position_m, masses[1].position_m],
            acceleration_m_s2: [masses[0].acceleration_m_s2, masses[1].acceleration_m_s2],
            yaw_rad,
        };
        if state.masses.len() < 2 {
            return TiltOutcome::Tilted { divergent_rad: 0.0 };
        }
        let slope = self.slope_term(model, state);
        let disturbance = state.tilt_disturbance;
        let (mut psi, mut rate) = (tilt.angle_rad, tilt.rate_rad_s);
        let mut previous = at(&state.masses, state.yaw_rad);
        let mut previous_time = 0.0;
        for sample in &plan.samples {
            if sample.masses.len() < 2 || previous_time >= until_s - 1e-9 {
                break;
            }
            let next = at(&sample.masses, sample.yaw_rad);
            let dt = (sample.time_s - previous_time) / self.substeps as f64;
            let (ch, sh) = ((omega * dt).cosh(), (omega * dt).sinh());
            for i in 0..self.substeps {
                let f = (i as f64 + 0.5) / self.substeps as f64;
                let u = Instant::lerp(&previous, &next, f).tilt_acceleration(model, 0.0)
                    + slope
                    + disturbance.mean_over(previous_time + i as f64 * dt, dt);
                // psi'' = omega^2 (psi + u / omega^2): exact for u held.
                let shifted = psi + u / model.omega_sq;
                let new_shifted = shifted * ch + rate / omega * sh;
                let (psi_before, rate_before) = (psi, rate);
                rate = shifted * omega * sh + rate * ch;
                psi = new_shifted - u / model.omega_sq;
                if psi <= 0.0 {
                    // the rate where psi crosses 0 within the substep
                    let f = psi_before / (psi_before - psi).max(f64::MIN_POSITIVE);
                    return TiltOutcome::Lands {
                        rate_rad_s: rate_before + f.clamp(0.0, 1.0) * (rate - rate_before),
                    };
                }
                if psi >= tip {
                    return TiltOutcome::Falls {
                        after_s: previous_time + (i + 1) as f64 * dt,
                    };
                }
            }
            previous = next;
            previous_time = sample.time_s;
        }
        TiltOutcome::Tilted {
            divergent_rad: psi + rate / omega,
        }
    }
}

/// The decision for a recovery plan whose own check says `feasible` (and
/// whether it rocks over a wheel), given both plans' predicted outcomes.
pub(crate) fn decide(
    recovery: TiltOutcome,
    balanced: TiltOutcome,
    feasible: bool,
    rocks: bool,
    margin: f64,
) -> RecoveryDecision {
    if rocks {
        RecoveryDecision::DeclinedInfeasible
    } else if recovery.better_than(&balanced, margin) {
        RecoveryDecision::Used
    } else if feasible {
        RecoveryDecision::DeclinedNoBetter
    } else {
        RecoveryDecision::DeclinedInfeasible
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_qp_formulation::{MpcProblem, MpcSettings, ProblemKind, TiltState};

    fn tilted(model: &RobotModel, angle_rad: f64, rate_rad_s: f64) -> MpcState {
        let mut state = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
        state.tilt = Some(TiltState {
            lifted_wheel: 0,
            angle_rad,
            rate_rad_s,
        });
        state
    }

    /// Pepper, its predictor, a plan that stands still over the horizon, the
    /// tilt model of the edge lifting FL and its balance angle at rest.
    fn at_rest() -> (RobotModel, TiltPredictor, Plan, TiltModel, f64) {
        let model = RobotModel::pepper().expect("model");
        let predictor = TiltPredictor::new(&model).expect("predictor");
        let problem = MpcProblem::new(
            &model,
            &MpcSettings::default(),
            ProblemKind::Balanced,
            model.flat_gravity(),
        )
        .expect("problem");
        let mut plan = problem.new_plan();
        let rest = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        for (k, s) in plan.samples.iter_mut().enumerate() {
            s.time_s = 0.1 * (k + 1) as f64;
            s.masses.clone_from(&rest.masses);
        }
        let tilt = model.tilt_model(0, model.flat_gravity()).expect("tilt");
        let offsets = model.reference_offsets_m();
        let psi_eq = -tilt.tilt_acceleration(0.0, &offsets, &[[0.0; 2]; 2]) / tilt.omega_sq;
        (model, predictor, plan, tilt, psi_eq)
    }

    /// A plan that stands still (every sample at rest) lets a tilt fall or
    /// come back exactly as the closed form of `psi'' = omega^2 psi + k`.
    #[test]
    fn a_plan_at_rest_follows_the_closed_form_of_the_tilt() {
        let (model, predictor, plan, tilt, psi_eq) = at_rest();
        assert!(psi_eq > 0.0, "the robot at rest tips back: {psi_eq}");
        // Below the balance angle at rest the tilt comes back and lands.
        let state = tilted(&model, 0.5 * psi_eq, 0.0);
        let TiltOutcome::Lands { rate_rad_s } = predictor.outcome(&state, &plan, 1.6) else {
            panic!("expected a landing");
        };
        // Energy of the linear system: rate^2 = omega^2 ((psi0 - eq)^2 - eq^2).
        let omega = tilt.omega_rad_s();
        let expected = omega * ((0.5 * psi_eq).powi(2) - psi_eq.powi(2)).abs().sqrt();
        assert!(
            (rate_rad_s.abs() - expected).abs() < 1e-3 * expected,
            "{rate_rad_s} vs {expected}"
        );
        // Above it, the tilt diverges and falls.
        let state = tilted(&model, 1.2 * psi_eq, 0.3);
        assert!(matches!(
            predictor.outcome(&state, &plan, 1.6),
            TiltOutcome::Falls { after_s } if after_s > 0.0 && after_s <= 1.6
        ));
        // Over a window shorter than its return, the tilt that lands later
        // is still tilted there, coming back (its divergent part below the
        // start).
        let state = tilted(&model, 0.5 * psi_eq, 0.0);
        let TiltOutcome::Tilted { divergent_rad } = predictor.outcome(&state, &plan, 0.1) else {
            panic!("expected a tilt still coming back");
        };
        assert!(divergent_rad < 0.5 * psi_eq, "{divergent_rad} vs {psi_eq}");
    }

    /// Backwards the robot can rock over the back wheel alone: the lean is
    /// straight back, 59° off either rear edge's normal.
    #[test]
    fn a_lean_over_the_back_wheel_is_off_both_rear_edges() {
        let model = RobotModel::pepper().expect("model");
        let p = TiltPredictor::new(&model).expect("predictor");
        for wheel in [0, 1] {
            assert!(p.off_edge(wheel, [-0.05, 0.0], 0.01, 0.35));
            let n = model
                .support_triangle()
                .edge_lifting(wheel)
                .expect("edge")
                .normal;
            assert!(!p.off_edge(wheel, [0.05 * n[0], 0.05 * n[1]], 0.01, 0.35));
            // too small a lean is not judged
            assert!(!p.off_edge(wheel, [-0.005, 0.0], 0.01, 0.35));
        }
    }

    #[test]
    fn names_are_the_serialized_ones() {
        for (code, d) in RecoveryDecision::ALL.iter().enumerate() {
            assert_eq!(serde_json::to_value(d).expect("json"), d.name());
            assert_eq!(d.code(), code as u32);
        }
    }

    /// The slope's moment moves the balance angle: a tilt that comes back
    /// on flat ground falls on a slope that pulls across the edge.
    #[test]
    fn the_slope_across_the_edge_moves_the_balance_angle() {
        let (model, predictor, plan, tilt, psi_eq) = at_rest();
        let mut state = tilted(&model, 0.75 * psi_eq, 0.0);
        assert!(matches!(
            predictor.outcome(&state, &plan, 1.6),
            TiltOutcome::Lands { .. }
        ));
        // g_n such that the balance angle halves: S g_n / I = omega^2 psi_eq / 2.
        let g_n =
            0.5 * tilt.omega_sq * psi_eq * tilt.inertia_kg_m2 / model.reduced.sum_mass_height();
        let n = tilt.edge.normal;
        state.gravity_m_s2 = [g_n * n[0], g_n * n[1], -9.81];
        assert!(!matches!(
            predictor.outcome(&state, &plan, 1.6),
            TiltOutcome::Lands { .. }
        ));
    }

    #[test]
    fn the_recovery_is_used_only_when_strictly_better() {
        let lands = |r: f64| TiltOutcome::Lands { rate_rad_s: r };
        let falls = |t: f64| TiltOutcome::Falls { after_s: t };
        let d = |r, b, feasible| decide(r, b, feasible, false, 0.02);
        assert_eq!(d(lands(-0.1), falls(0.5), true), RecoveryDecision::Used);
        assert_eq!(d(lands(-0.1), lands(-0.3), true), RecoveryDecision::Used);
        assert_eq!(
            d(lands(-0.29), lands(-0.3), true),
            RecoveryDecision::DeclinedNoBetter
        );
        assert_eq!(
            d(falls(0.5), falls(0.51), true),
            RecoveryDecision::DeclinedNoBetter
        );
        // of two falls, the later one is better
        assert_eq!(d(falls(0.8), falls(0.5), true), RecoveryDecision::Used);
        assert_eq!(
            d(
                TiltOutcome::Tilted { divergent_rad: 0.1 },
                lands(-0.5),
                false
            ),
            RecoveryDecision::DeclinedInfeasible
        );
        assert_eq!(
            decide(lands(-0.1), falls(0.5), true, true, 0.02),
            RecoveryDecision::DeclinedInfeasible
        );
    }
}
