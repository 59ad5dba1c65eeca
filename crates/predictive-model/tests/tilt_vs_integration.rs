//! The discretized, condensed tilt system matches a fine RK4 integration of
//! the continuous tilt dynamics of docs/math.md §5 (through the model
//! crate's `TiltModel::tilt_acceleration`).

use omnimpc_model::{RobotModel, TiltModel, gravity_on_slope};
use omnimpc_predictive_model::TiltPrediction;
use proptest::prelude::*;

/// Continuous state: per mass (normal position, velocity, acceleration), then psi, psi'.
fn derivative(model: &TiltModel, x: &[f64], jerks: &[f64], normal: [f64; 2]) -> Vec<f64> {
    let n = jerks.len();
    let mut dx = vec![0.0; x.len()];
    let mut offsets = vec![[0.0; 2]; n];
    let mut accelerations = vec![[0.0; 2]; n];
    for j in 0..n {
        dx[3 * j] = x[3 * j + 1];
        dx[3 * j + 1] = x[3 * j + 2];
        dx[3 * j + 2] = jerks[j];
        let off = x[3 * j] - x[0];
        offsets[j] = [off * normal[0], off * normal[1]];
        accelerations[j] = [x[3 * j + 2] * normal[0], x[3 * j + 2] * normal[1]];
    }
    dx[3 * n] = x[3 * n + 1];
    dx[3 * n + 1] = model.tilt_acceleration(x[3 * n], &offsets, &accelerations);
    dx
}

fn rk4(
    model: &TiltModel,
    x: &mut [f64],
    jerks: &[f64],
    normal: [f64; 2],
    duration: f64,
    substeps: usize,
) {
    let h = duration / substeps as f64;
    for _ in 0..substeps {
        let k1 = derivative(model, x, jerks, normal);
        let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, b)| a + 0.5 * h * b).collect();
        let k2 = derivative(model, &x2, jerks, normal);
        let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, b)| a + 0.5 * h * b).collect();
        let k3 = derivative(model, &x3, jerks, normal);
        let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, b)| a + h * b).collect();
        let k4 = derivative(model, &x4, jerks, normal);
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn condensed_tilt_matches_rk4(
        lifted in 0usize..3,
        slope_deg in 0.0f64..5.0,
        heading in -3.2f64..3.2,
        psi0 in 0.0f64..0.08,
        rate0 in -0.3f64..0.3,
        offset in -0.05f64..0.05,
        jerks in prop::collection::vec(-3.0f64..3.0, 32),
    ) {
        let robot = RobotModel::pepper().unwrap();
        let gravity = gravity_on_slope(9.81, slope_deg.to_radians(), heading);
        let model = robot.tilt_model(lifted, gravity).unwrap();
        let normal = model.edge.normal;
        let steps = 16;
        let period = 0.1;
        let prediction = TiltPrediction::new(&model, period, steps).unwrap();
        // base at 0 with some motion, upper body offset along the normal
        let x0 = vec![0.0, 0.1, -0.2, offset, 0.05, 0.1, psi0, rate0];
        // inputs stacked per mass: jerks[0..16] base, jerks[16..32] body
        let mut angle = vec![0.0; steps];
        let mut rate = vec![0.0; steps];
        prediction.angle.predict(&x0, &jerks, model.constant, &mut angle).unwrap();
        prediction.rate.predict(&x0, &jerks, model.constant, &mut rate).unwrap();
        let mut x = x0.clone();
        for k in 0..steps {
            rk4(&model, &mut x, &[jerks[k], jerks[steps + k]], normal, period, 200);
            prop_assert!((angle[k] - x[6]).abs() < 1e-6, "psi sample {}: {} vs {}", k, angle[k], x[6]);
            prop_assert!((rate[k] - x[7]).abs() < 1e-6, "psi' sample {}: {} vs {}", k, rate[k], x[7]);
        }
    }
}

#[test]
fn one_step_discretization_matches_rk4_for_a_control_period() {
    let robot = RobotModel::pepper().unwrap();
    let model = robot.tilt_model(2, robot.flat_gravity()).unwrap();
    let d = omnimpc_predictive_model::TiltDiscretization::new(&model, 0.01).unwrap();
    let x0 = [0.0, 0.2, 0.3, 0.02, -0.1, 0.5, 0.05, 0.2];
    let mut next = [0.0; 8];
    d.step(&x0, &[4.0, -7.0], model.constant, &mut next)
        .unwrap();
    let mut x = x0.to_vec();
    rk4(&model, &mut x, &[4.0, -7.0], model.edge.normal, 0.01, 100);
    for i in 0..8 {
        assert!(
            (next[i] - x[i]).abs() < 1e-10,
            "state {i}: {} vs {}",
            next[i],
            x[i]
        );
    }
}
