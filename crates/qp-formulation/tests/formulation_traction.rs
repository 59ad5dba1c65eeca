//! The traction rows (`limits.traction_mu`): driving uphill on 5° with
//! μ = 0.3, every wheel's planned traction over the rows' samples,
//! recomputed from the decoded plan by the model's traction maps (ground
//! force from the planned accelerations and the slope's gravity, normal
//! forces from the planned CoP), stays within `(mu - margin) N`; the same
//! plan without the rows exceeds it. On 8° standing still in the rest
//! posture needs more than the cap (found here from the model's CoP of the
//! masses at rest): meeting the rows means running downhill, so the rows
//! that hold the robot are released (`limits.traction_keeps_hold`), and
//! the others still bind. A turning reference exercises the rows' rebuild
//! after a yaw replan in place.

mod common;

use omnimpc_model::{RobotModel, gravity_on_slope};
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcSettings, MpcState, Plan, ProblemKind, Reference,
};

/// The largest `|f_i| - cap N_i` (per unit of the normal load) over the
/// first `samples` samples of `plan`: of every wheel, and of the wheels
/// whose traction points downhill (the rows a release keeps: they do not
/// hold the robot against the slope).
struct Excess {
    all: f64,
    against_hold: f64,
}

fn worst_excess(
    model: &RobotModel,
    plan: &Plan,
    gravity: [f64; 3],
    cap: f64,
    samples: usize,
) -> Excess {
    let traction = model.traction().unwrap();
    let masses: Vec<f64> = model.reduced.masses.iter().map(|p| p.mass_kg).collect();
    let total: f64 = masses.iter().sum();
    let load = -total * gravity[2];
    // the traction standing still needs, per wheel (yaw 0 on these drives
    // when it matters: the release test does not turn)
    let hold = traction.wheel_forces(
        [-total * gravity[0], -total * gravity[1]],
        0.0,
        [0.0; 2],
        load,
    );
    let mut e = Excess {
        all: f64::NEG_INFINITY,
        against_hold: f64::NEG_INFINITY,
    };
    for s in &plan.samples[..samples] {
        for (w, h) in s
            .wheel_forces(&traction, &masses, gravity)
            .iter()
            .zip(&hold)
        {
            let excess = (w.tangential_n.abs() - cap * w.normal_n) / load;
            e.all = e.all.max(excess);
            if w.tangential_n * h.tangential_n <= 0.0 {
                e.against_hold = e.against_hold.max(excess);
            }
        }
    }
    e
}

/// What a closed-loop drive of the plans showed.
struct Drive {
    /// Largest excess over the cap, of every wheel and of the wheels whose
    /// hold-direction rows were not released that cycle.
    excess: f64,
    kept_excess: f64,
    /// Largest traction slack.
    slack: f64,
    /// Cycles that released the hold-direction rows, and the first.
    released_cycles: usize,
    first_released: Option<usize>,
    /// Lowest planned base velocity along the robot's heading (uphill), m/s.
    lowest_velocity_m_s: f64,
}

/// `cycles` closed-loop cycles (the plan's next state fed back) from rest
/// uphill on `slope_deg`.
fn drive(mu: f64, slope_deg: f64, yaw_rate: f64, cycles: usize) -> Drive {
    let mut config = MpcSettings::default();
    config.limits.traction_mu = mu;
    drive_with(&config, slope_deg, yaw_rate, cycles, None)
}

/// [`drive`] with `config` and the problem built for `built_gravity`
/// (default: the slope's) while every cycle's state carries the slope's
/// gravity.
fn drive_with(
    config: &MpcSettings,
    slope_deg: f64,
    yaw_rate: f64,
    cycles: usize,
    built_gravity: Option<[f64; 3]>,
) -> Drive {
    let model = RobotModel::pepper().unwrap();
    let gravity = slope_gravity(&model, slope_deg);
    let built = built_gravity.unwrap_or(gravity);
    let mut problem = MpcProblem::new(&model, config, ProblemKind::Balanced, built).unwrap();
    let mut solver = ActiveSetSolver::default();
    let mut plan = problem.new_plan();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    state.gravity_m_s2 = gravity;
    let reference = Reference {
        velocity_m_s: [0.5, 0.0],
        yaw_rate_rad_s: yaw_rate,
        ..Reference::default()
    };
    let cap = 0.3 - config.limits.traction_margin;
    let samples = config.limits.traction_samples;
    let mut d = Drive {
        excess: f64::NEG_INFINITY,
        kept_excess: f64::NEG_INFINITY,
        slack: 0.0,
        released_cycles: 0,
        first_released: None,
        lowest_velocity_m_s: f64::INFINITY,
    };
    for cycle in 0..cycles {
        common::solve_cycle(&mut problem, &mut solver, &state, &reference, &mut plan);
        let excess = worst_excess(&model, &plan, gravity, cap, samples);
        d.excess = d.excess.max(excess.all);
        d.kept_excess = d.kept_excess.max(if plan.traction_hold_released {
            excess.against_hold
        } else {
            excess.all
        });
        d.slack = d.slack.max(plan.slacks.traction);
        if plan.traction_hold_released {
            d.released_cycles += 1;
            d.first_released.get_or_insert(cycle);
        }
        state = plan.next_state.clone();
        let (s, c) = state.yaw_rad.sin_cos();
        let v = state.masses[0].velocity_m_s;
        d.lowest_velocity_m_s = d.lowest_velocity_m_s.min(c * v[0] + s * v[1]);
    }
    d
}

/// Gravity on a slope of `slope_deg` rising along +x (the robot at yaw 0
/// faces uphill).
fn slope_gravity(model: &RobotModel, slope_deg: f64) -> [f64; 3] {
    gravity_on_slope(
        model.gravity_m_s2,
        slope_deg.to_radians(),
        std::f64::consts::PI,
    )
}

/// `max_i (|f_i| - cap N_i) / W` standing still on `slope_deg` in the
/// rest posture: the model's CoP of its masses at their reference offsets
/// with no acceleration, its traction split.
fn rest_hold_excess(slope_deg: f64, cap: f64) -> f64 {
    let model = RobotModel::pepper().unwrap();
    let gravity = slope_gravity(&model, slope_deg);
    let traction = model.traction().unwrap();
    let reduced = &model.reduced;
    let total = reduced.total_mass_kg();
    let load = -total * gravity[2];
    let offsets = model.reference_offsets_m();
    // relative to the base mass, as the traction maps take the CoP
    let positions: Vec<[f64; 2]> = offsets
        .iter()
        .map(|r| [r[0] - offsets[0][0], r[1] - offsets[0][1]])
        .collect();
    let zero = vec![[0.0; 2]; reduced.len()];
    let cop = reduced.cop(&positions, &zero, gravity).unwrap();
    traction
        .wheel_forces([-total * gravity[0], -total * gravity[1]], 0.0, cop, load)
        .iter()
        .map(|w| (w.tangential_n.abs() - cap * w.normal_n) / load)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn uphill_on_5_degrees_the_planned_traction_stays_within_the_cap() {
    let cap = 0.3 - MpcSettings::default().limits.traction_margin;
    assert!(
        rest_hold_excess(5.0, cap) < 0.0,
        "standing on 5° fits the cap"
    );
    let with_rows = drive(0.3, 5.0, 0.0, 60);
    let without = drive(0.0, 5.0, 0.0, 60);
    assert_eq!(with_rows.slack, 0.0, "the rows were feasible");
    assert_eq!(with_rows.released_cycles, 0, "standing on 5° fits the cap");
    assert!(
        with_rows.excess <= 1e-7,
        "excess {} of the load with the rows",
        with_rows.excess
    );
    assert!(
        without.excess > 0.01,
        "without the rows the plan needs more: {}",
        without.excess
    );
}

#[test]
fn on_8_degrees_the_rows_holding_the_robot_are_released_from_the_first_cycle() {
    let cap = 0.3 - MpcSettings::default().limits.traction_margin;
    let rest = rest_hold_excess(8.0, cap);
    assert!(
        rest > 1e-3,
        "standing on 8° at rest needs more than the cap: {rest}"
    );
    let d = drive(0.3, 8.0, 0.0, 60);
    assert_eq!(d.first_released, Some(0), "released from the start");
    assert!(
        d.kept_excess <= 1e-7 + d.slack,
        "the rows that stay exceed the cap by {} (slack {})",
        d.kept_excess,
        d.slack
    );
}

#[test]
fn on_8_degrees_keeping_the_hold_stops_the_plan_running_downhill() {
    let mut config = MpcSettings::default();
    config.limits.traction_mu = 0.3;
    let held = drive_with(&config, 8.0, 0.0, 150, None);
    config.limits.traction_keeps_hold = false;
    let strict = drive_with(&config, 8.0, 0.0, 150, None);
    assert_eq!(strict.released_cycles, 0);
    assert!(
        strict.lowest_velocity_m_s < -0.1,
        "without the hold the plan meets the cap by accelerating downhill: {}",
        strict.lowest_velocity_m_s
    );
    assert!(
        strict.excess <= 1e-7 + strict.slack,
        "the strict rows bind: excess {}",
        strict.excess
    );
    assert!(
        held.lowest_velocity_m_s > -0.02,
        "with the hold the robot does not run downhill: {}",
        held.lowest_velocity_m_s
    );
}

#[test]
fn the_rows_take_the_cycles_normal_load_not_the_constructions() {
    // built on flat ground (as the controller builds it), then on the 5°
    // slope: the normal load is `M g cos(5°)`, 0.4 % below the flat one,
    // which the rows must not keep
    let flat = [0.0, 0.0, -RobotModel::pepper().unwrap().gravity_m_s2];
    let mut config = MpcSettings::default();
    config.limits.traction_mu = 0.3;
    let d = drive_with(&config, 5.0, 0.0, 60, Some(flat));
    assert_eq!(d.slack, 0.0, "the rows were feasible");
    assert!(
        d.excess <= 1e-7,
        "excess {} of the load with the rows",
        d.excess
    );
}

#[test]
fn the_rows_follow_a_yaw_replan() {
    let d = drive(0.3, 5.0, 0.8, 60);
    assert_eq!(d.released_cycles, 0);
    assert!(
        d.excess <= 1e-7 + d.slack,
        "excess {} (slack {}) while turning",
        d.excess,
        d.slack
    );
}

#[test]
fn a_margin_at_or_above_mu_is_an_error() {
    let mut config = MpcSettings::default();
    config.limits.traction_mu = 0.3;
    config.limits.traction_margin = 0.3;
    let e = config.validate().unwrap_err().to_string();
    assert!(e.contains("limits.traction_margin"), "{e}");
}
