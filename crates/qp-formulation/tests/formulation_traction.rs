//! The traction rows (`limits.traction_mu`): driving uphill on an 8° slope
//! with μ = 0.3, every wheel's planned traction over the rows' samples,
//! recomputed from the decoded plan by the model's traction maps (ground
//! force from the planned accelerations and the slope's gravity, normal
//! forces from the planned CoP), stays within `(mu - margin) N`; the same
//! plan without the rows exceeds it. A turning reference exercises the
//! rows' rebuild after a yaw replan in place.

mod common;

use omnimpc_model::{RobotModel, gravity_on_slope};
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcSettings, MpcState, Plan, ProblemKind, Reference,
};

/// The largest `|f_i| - cap N_i` (per unit of the normal load) over the
/// first `samples` samples of `plan`.
fn worst_excess(
    model: &RobotModel,
    plan: &Plan,
    gravity: [f64; 3],
    cap: f64,
    samples: usize,
) -> f64 {
    let traction = model.traction().unwrap();
    let masses: Vec<f64> = model.reduced.masses.iter().map(|p| p.mass_kg).collect();
    let load = -masses.iter().sum::<f64>() * gravity[2];
    let mut worst = f64::NEG_INFINITY;
    for s in &plan.samples[..samples] {
        for w in s.wheel_forces(&traction, &masses, gravity) {
            worst = worst.max((w.tangential_n.abs() - cap * w.normal_n) / load);
        }
    }
    worst
}

/// Worst excess over `cycles` closed-loop cycles (the plan's next state fed
/// back) from rest uphill, and the largest traction slack.
fn drive(mu: f64, yaw_rate: f64, cycles: usize) -> (f64, f64) {
    drive_built_with(mu, yaw_rate, cycles, None)
}

/// [`drive`] with the problem built for `built_gravity` (default: the
/// slope's) while every cycle's state carries the slope's gravity.
fn drive_built_with(
    mu: f64,
    yaw_rate: f64,
    cycles: usize,
    built_gravity: Option<[f64; 3]>,
) -> (f64, f64) {
    let model = RobotModel::pepper().unwrap();
    let mut config = MpcSettings::default();
    config.limits.traction_mu = mu;
    let gravity = gravity_on_slope(model.gravity_m_s2, 8f64.to_radians(), std::f64::consts::PI);
    let built = built_gravity.unwrap_or(gravity);
    let mut problem = MpcProblem::new(&model, &config, ProblemKind::Balanced, built).unwrap();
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
    let (mut worst, mut slack) = (f64::NEG_INFINITY, 0.0f64);
    for _ in 0..cycles {
        common::solve_cycle(&mut problem, &mut solver, &state, &reference, &mut plan);
        worst = worst.max(worst_excess(&model, &plan, gravity, cap, samples));
        slack = slack.max(plan.slacks.traction);
        state = plan.next_state.clone();
    }
    (worst, slack)
}

#[test]
fn uphill_on_mu_0_3_the_planned_traction_stays_within_the_cap() {
    let (with_rows, slack) = drive(0.3, 0.0, 60);
    let (without, _) = drive(0.0, 0.0, 60);
    assert_eq!(slack, 0.0, "the rows were feasible");
    assert!(
        with_rows <= 1e-7,
        "excess {with_rows} of the load with the rows"
    );
    assert!(
        without > 0.01,
        "without the rows the plan needs more: {without}"
    );
}

#[test]
fn the_rows_take_the_cycles_normal_load_not_the_constructions() {
    // built on flat ground (as the controller builds it), then on the 8°
    // slope: the normal load is `M g cos(8°)`, 1 % below the flat one,
    // which the rows must not keep
    let flat = [0.0, 0.0, -RobotModel::pepper().unwrap().gravity_m_s2];
    let (with_rows, slack) = drive_built_with(0.3, 0.0, 60, Some(flat));
    assert_eq!(slack, 0.0, "the rows were feasible");
    assert!(
        with_rows <= 1e-7,
        "excess {with_rows} of the load with the rows"
    );
}

#[test]
fn the_rows_follow_a_yaw_replan() {
    let (with_rows, slack) = drive(0.3, 0.8, 60);
    assert!(
        with_rows <= 1e-7 + slack,
        "excess {with_rows} (slack {slack}) while turning"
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
