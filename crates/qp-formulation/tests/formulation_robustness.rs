//! Disturbed initial states and unreachable references always give a plan:
//! the softened rows absorb what the state makes infeasible, the slacks
//! report it, and they are zero again from a feasible state.

mod common;

use common::balanced;
use omnimpc_model::{RobotModel, gravity_on_slope};
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, MassState, MpcProblem, MpcState,
    ProblemKind, QpSolver, Reference,
};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn every_disturbed_state_gets_a_plan(
        base_velocity in prop::array::uniform2(-1.2f64..1.2),
        base_acceleration in prop::array::uniform2(-3.0f64..3.0),
        body_offset in prop::array::uniform2(-0.15f64..0.15),
        body_velocity in prop::array::uniform2(-1.0f64..1.0),
        body_acceleration in prop::array::uniform2(-4.0f64..4.0),
        yaw in -3.2f64..3.2,
        yaw_rate in -2.5f64..2.5,
        reference in prop::array::uniform3(-3.0f64..3.0),
        slope_deg in 0.0f64..8.0,
        landing in any::<bool>(),
    ) {
        let model = RobotModel::pepper().unwrap();
        let config = MpcSettings::default();
        let gravity = gravity_on_slope(9.81, slope_deg.to_radians(), 1.0);
        let kind = if landing { ProblemKind::Landing } else { ProblemKind::Balanced };
        let mut problem = MpcProblem::new(&model, &config, kind, gravity).unwrap();
        let mut state = MpcState::at_rest(&model, [2.0, -1.0], yaw);
        state.gravity_m_s2 = gravity;
        state.yaw_rate_rad_s = yaw_rate;
        state.masses[0].velocity_m_s = base_velocity;
        state.masses[0].acceleration_m_s2 = base_acceleration;
        let b = state.masses[0].position_m;
        state.masses[1] = MassState {
            position_m: [state.masses[1].position_m[0] + body_offset[0], b[1] + body_offset[1]],
            velocity_m_s: body_velocity,
            acceleration_m_s2: body_acceleration,
        };
        let reference = Reference { velocity_m_s: [reference[0], reference[1]], yaw_rate_rad_s: reference[2], position_m: None };
        problem.update(&state, &reference).unwrap();
        let mut plan = problem.new_plan();
        // A cold solve from a strongly disturbed state can need more than the
        // default 1000 active-set changes (measured up to about 1200 here).
        let mut active = ActiveSetSolver::new(ActiveSetSettings { max_iterations: 20_000, ..ActiveSetSettings::default() }).unwrap();
        active.prepare(problem.qp()).unwrap();
        let a = active.solve(problem.qp());
        prop_assert!(a.is_ok(), "active set: {:?}", a);
        problem.decode(active.solution(), &state, &mut plan).unwrap();
        prop_assert!(plan.samples.iter().all(|s| s.masses.iter().all(|m| m.position_m.iter().all(|v| v.is_finite()))));
        let mut clarabel = ClarabelSolver::new(Default::default()).unwrap();
        clarabel.prepare(problem.qp()).unwrap();
        let c = clarabel.solve(problem.qp());
        prop_assert!(c.is_ok(), "clarabel: {:?}", c);
        let (ia, ic) = (a.unwrap(), c.unwrap());
        if ia.iterations > 500 {
            println!("cold active-set solve of a disturbed state: {} iterations", ia.iterations);
        }
        let (oa, oc) = (ia.objective, ic.objective);
        prop_assert!((oa - oc).abs() <= 1e-6 * oa.abs().max(oc.abs()).max(1.0), "{} vs {}", oa, oc);
    }
}

#[test]
fn slacks_report_a_disturbance_and_vanish_from_rest() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    // upper body thrown 0.15 m forward (beyond the 0.08 m box) and moving on
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    state.masses[1].position_m[0] += 0.15;
    state.masses[1].velocity_m_s = [0.8, 0.0];
    problem.update(&state, &Reference::default()).unwrap();
    solver.prepare(problem.qp()).unwrap();
    solver.solve(problem.qp()).unwrap();
    problem
        .decode(solver.solution(), &state, &mut plan)
        .unwrap();
    println!("disturbed: {:?}", plan.slacks);
    assert!(plan.slacks.body_offset_m > 0.05, "{:?}", plan.slacks);
    let rest = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
    problem.update(&rest, &Reference::default()).unwrap();
    solver.solve(problem.qp()).unwrap();
    problem.decode(solver.solution(), &rest, &mut plan).unwrap();
    assert!(plan.slacks.max() < 1e-9, "{:?}", plan.slacks);
}
