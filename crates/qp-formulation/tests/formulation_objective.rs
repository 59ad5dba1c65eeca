//! `H` and `g` encode the stated cost: differences of the QP objective between
//! two jerk sequences equal differences of the cost computed directly from a
//! step-by-step simulation of those jerks (CoP from the model's formula).

use omnimpc_model::RobotModel;
use omnimpc_predictive_model::JerkIntegrator;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{MassState, MpcProblem, MpcState, ProblemKind, Reference};
use proptest::prelude::*;

/// Direct cost (without slacks): velocity tracking, CoP centering, posture, jerk.
fn direct_cost(
    model: &RobotModel,
    config: &MpcSettings,
    state: &MpcState,
    reference: &Reference,
    jerks: &[f64],
    steps: usize,
) -> f64 {
    let w = &config.weights;
    let t = config.horizon.sampling_period_s;
    let integrator = JerkIntegrator::new(t);
    let masses = state.masses.len();
    // x[(mass, axis)] = (p, v, a), relative to the initial base mass
    let b0 = state.masses[0].position_m;
    let mut x: Vec<[f64; 3]> = (0..2 * masses)
        .map(|i| {
            let m = &state.masses[i / 2];
            let a = i % 2;
            [
                m.position_m[a] - b0[a],
                m.velocity_m_s[a],
                m.acceleration_m_s2[a],
            ]
        })
        .collect();
    let offsets = model.reference_offsets_m();
    let incentre = model.support_triangle().incircle().0;
    let mut cost = 0.0;
    for k in 0..steps {
        for i in 0..2 * masses {
            x[i] = integrator.step(x[i], jerks[i * steps + k]);
        }
        let p: Vec<[f64; 2]> = (0..masses)
            .map(|j| [x[2 * j][0], x[2 * j + 1][0]])
            .collect();
        let a: Vec<[f64; 2]> = (0..masses)
            .map(|j| [x[2 * j][2], x[2 * j + 1][2]])
            .collect();
        let d = model.reduced.cop(&p, &a, state.gravity_m_s2).unwrap();
        for axis in 0..2 {
            let v = x[axis][1];
            cost += 0.5 * w.velocity_tracking * (v - reference.velocity_m_s[axis]).powi(2);
            cost += 0.5 * w.cop_centering * (d[axis] - p[0][axis] - incentre[axis]).powi(2);
            for j in 1..masses {
                cost += 0.5 * w.posture * (p[j][axis] - p[0][axis] - offsets[j][axis]).powi(2);
            }
        }
    }
    cost + 0.5 * w.balanced_jerk * jerks.iter().map(|j| j * j).sum::<f64>()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn qp_objective_differences_equal_direct_cost_differences(
        j1 in prop::collection::vec(-3.0f64..3.0, 64),
        j2 in prop::collection::vec(-3.0f64..3.0, 64),
        v0 in -0.3f64..0.3,
        offset in -0.03f64..0.03,
    ) {
        let model = RobotModel::pepper().unwrap();
        let config = MpcSettings::default();
        let steps = config.horizon.steps;
        let mut problem = MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
        let mut state = MpcState::at_rest(&model, [0.4, -0.1], 0.0);
        state.masses[0].velocity_m_s = [v0, 0.1];
        state.masses[1] = MassState { velocity_m_s: [v0, 0.0], acceleration_m_s2: [0.2, -0.1], ..state.masses[1] };
        state.masses[1].position_m[0] += offset;
        let reference = Reference { velocity_m_s: [0.3, -0.1], ..Reference::default() };
        problem.update(&state, &reference).unwrap();
        let qp = problem.qp();
        let extend = |j: &[f64]| {
            let mut x = vec![0.0; qp.n()];
            x[..j.len()].copy_from_slice(j);
            x
        };
        prop_assert_eq!(problem.jerk_variables(), 4 * steps);
        let (x1, x2) = (extend(&j1), extend(&j2));
        let qp_difference = qp.objective(&x1) - qp.objective(&x2);
        let direct = direct_cost(&model, &config, &state, &reference, &j1, steps) - direct_cost(&model, &config, &state, &reference, &j2, steps);
        prop_assert!((qp_difference - direct).abs() <= 1e-9 * direct.abs().max(1.0), "{} vs {}", qp_difference, direct);
    }
}
