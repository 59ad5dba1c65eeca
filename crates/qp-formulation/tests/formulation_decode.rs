//! `MpcProblem::decode` (the plan by recurrence of the triple integrator)
//! against the dense condensed prediction `S x0 + U J` of every mass, axis and
//! sample, and the CoP from the model's formula, on a slope, turning.

use omnimpc_model::RobotModel;
use omnimpc_predictive_model::JerkPrediction;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{MpcProblem, MpcState, ProblemKind, Reference};

fn rotate(c: f64, s: f64, v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[test]
fn decoded_plan_is_the_dense_prediction() {
    let model = RobotModel::pepper().expect("model");
    let config = MpcSettings::default();
    let steps = config.horizon.steps;
    let period = config.horizon.sampling_period_s;
    let gravity = [0.4, -0.25, -9.79];
    for kind in [ProblemKind::Balanced, ProblemKind::Landing] {
        let mut problem = MpcProblem::new(&model, &config, kind, gravity).expect("problem");
        let mut state = MpcState::at_rest(&model, [0.3, -0.1], 0.4);
        state.masses[0].velocity_m_s = [0.2, 0.1];
        state.masses[0].acceleration_m_s2 = [-0.1, 0.3];
        state.masses[1].velocity_m_s = [0.25, 0.05];
        state.masses[1].acceleration_m_s2 = [0.5, -0.3];
        state.yaw_rate_rad_s = 0.2;
        state.gravity_m_s2 = gravity;
        let reference = Reference {
            velocity_m_s: [0.3, -0.1],
            yaw_rate_rad_s: 0.5,
            position_m: None,
        };
        problem.update(&state, &reference).expect("update");
        let n = problem.qp().n();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                if i < problem.jerk_variables() {
                    ((i * 7 % 11) as f64 - 5.0) * 0.3
                } else {
                    0.01 * i as f64
                }
            })
            .collect();
        let mut plan = problem.new_plan();
        problem.decode(&x, &state, &mut plan).expect("decode");

        let prediction = JerkPrediction::new(period, steps).expect("prediction");
        let (s0, c0) = state.yaw_rad.sin_cos();
        let origin = state.masses[0].position_m;
        let to_horizon = |v: [f64; 2]| rotate(c0, -s0, v);
        let coefficients = model.reduced.cop_coefficients(gravity);
        let gh = to_horizon([gravity[0], gravity[1]]);
        let offset = gh.map(|g| {
            model.reduced.sum_mass_height() * g / (model.reduced.total_mass_kg() * -gravity[2])
        });
        let mut cop = vec![offset; steps];
        let mut worst: f64 = 0.0;
        let mut check = |got: f64, expected: f64| {
            worst = worst.max((got - expected).abs() / expected.abs().max(1.0));
        };
        for (j, m) in state.masses.iter().enumerate() {
            let p0 = to_horizon([m.position_m[0] - origin[0], m.position_m[1] - origin[1]]);
            let v0 = to_horizon(m.velocity_m_s);
            let a0 = to_horizon(m.acceleration_m_s2);
            // [quantity][axis][sample], horizon frame
            let mut dense = [
                [vec![0.0; steps], vec![0.0; steps]],
                [vec![0.0; steps], vec![0.0; steps]],
                [vec![0.0; steps], vec![0.0; steps]],
            ];
            for axis in 0..2 {
                let x0 = [p0[axis], v0[axis], a0[axis]];
                let start = problem.jerk_index(j, axis, 0);
                let jerks = &x[start..start + steps];
                for (q, c) in [
                    &prediction.position,
                    &prediction.velocity,
                    &prediction.acceleration,
                ]
                .into_iter()
                .enumerate()
                {
                    c.predict(&x0, jerks, 0.0, &mut dense[q][axis])
                        .expect("predict");
                }
            }
            for k in 0..steps {
                let sample = &plan.samples[k].masses[j];
                let p = rotate(c0, s0, [dense[0][0][k], dense[0][1][k]]);
                let v = rotate(c0, s0, [dense[1][0][k], dense[1][1][k]]);
                let a = rotate(c0, s0, [dense[2][0][k], dense[2][1][k]]);
                for axis in 0..2 {
                    check(sample.position_m[axis], origin[axis] + p[axis]);
                    check(sample.velocity_m_s[axis], v[axis]);
                    check(sample.acceleration_m_s2[axis], a[axis]);
                    cop[k][axis] += coefficients.position[j] * dense[0][axis][k]
                        + coefficients.acceleration[j] * dense[2][axis][k];
                }
            }
        }
        for k in 0..steps {
            let d = rotate(c0, s0, cop[k]);
            for axis in 0..2 {
                check(plan.samples[k].cop_m[axis], origin[axis] + d[axis]);
            }
            assert!((plan.samples[k].time_s - (k + 1) as f64 * period).abs() < 1e-12);
            assert!(
                (plan.samples[k].yaw_rad - state.yaw_rad - problem.planned_yaw_change_rad()[k])
                    .abs()
                    < 1e-15
            );
        }
        assert!(
            worst < 1e-12,
            "{kind:?}: largest relative difference {worst:e}"
        );
    }
}
