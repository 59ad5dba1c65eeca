//! The condensed matrices reproduce a step-by-step simulation of the same jerks.

use omnimpc_model::RobotModel;
use omnimpc_predictive_model::{CopPrediction, JerkIntegrator, JerkPrediction};
use proptest::prelude::*;

fn simulate(x0: [f64; 3], jerks: &[f64], period: f64) -> Vec<[f64; 3]> {
    let integrator = JerkIntegrator::new(period);
    let mut x = x0;
    jerks
        .iter()
        .map(|&j| {
            x = integrator.step(x, j);
            x
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn position_velocity_acceleration_match_simulation(
        x0 in prop::array::uniform3(-2.0f64..2.0),
        jerks in prop::collection::vec(-20.0f64..20.0, 20),
        period in 0.01f64..0.2,
    ) {
        let prediction = JerkPrediction::new(period, jerks.len()).unwrap();
        let truth = simulate(x0, &jerks, period);
        let mut out = vec![0.0; jerks.len()];
        for (component, condensed) in [&prediction.position, &prediction.velocity, &prediction.acceleration].into_iter().enumerate() {
            condensed.predict(&x0, &jerks, 0.0, &mut out).unwrap();
            for (k, (o, t)) in out.iter().zip(&truth).enumerate() {
                prop_assert!((o - t[component]).abs() < 1e-9, "component {} sample {}: {} vs {}", component, k, o, t[component]);
            }
        }
    }

    #[test]
    fn cop_matches_the_model_cop_of_the_simulated_masses(
        base in prop::array::uniform3(-1.0f64..1.0),
        body in prop::array::uniform3(-1.0f64..1.0),
        jerk_base in prop::collection::vec(-10.0f64..10.0, 16),
        jerk_body in prop::collection::vec(-10.0f64..10.0, 16),
        slope_deg in 0.0f64..8.0,
    ) {
        let robot = RobotModel::pepper().unwrap();
        let gravity = omnimpc_model::gravity_on_slope(9.81, slope_deg.to_radians(), 0.0);
        let coefficients = robot.reduced.cop_coefficients(gravity);
        let jerk = JerkPrediction::new(0.1, 16).unwrap();
        let cop = CopPrediction::new(&jerk, &coefficients).unwrap();
        let mut out = vec![0.0; 16];
        cop.apply_free(&[base, body], coefficients.offset_m[0], &mut out).unwrap();
        for k in 0..16 {
            for t in 0..16 {
                out[k] += cop.forced[0][(k, t)] * jerk_base[t] + cop.forced[1][(k, t)] * jerk_body[t];
            }
        }
        let tb = simulate(base, &jerk_base, 0.1);
        let tc = simulate(body, &jerk_body, 0.1);
        for k in 0..16 {
            // x coordinate from the model's CoP formula, y fixed at zero
            let d = robot.reduced.cop(&[[tb[k][0], 0.0], [tc[k][0], 0.0]], &[[tb[k][2], 0.0], [tc[k][2], 0.0]], gravity).unwrap();
            prop_assert!((out[k] - d[0]).abs() < 1e-9, "sample {}: {} vs {}", k, out[k], d[0]);
        }
    }
}

#[test]
fn forced_matrices_are_lower_triangular_toeplitz() {
    let p = JerkPrediction::new(0.1, 12).unwrap();
    for u in [
        &p.position.forced[0],
        &p.velocity.forced[0],
        &p.acceleration.forced[0],
    ] {
        for k in 0..12 {
            for t in 0..12 {
                if t > k {
                    assert_eq!(u[(k, t)], 0.0);
                } else if k > 0 && t > 0 {
                    assert_eq!(u[(k, t)], u[(k - 1, t - 1)]);
                }
            }
        }
    }
    // first sample: B of the integrator
    assert!((p.position.forced[0][(0, 0)] - 0.1f64.powi(3) / 6.0).abs() < 1e-16);
}

#[test]
fn wrong_buffer_lengths_are_errors() {
    let p = JerkPrediction::new(0.1, 4).unwrap();
    let mut out = [0.0; 3];
    assert!(p.position.apply_free(&[0.0; 3], 0.0, &mut out).is_err());
    let mut out = [0.0; 4];
    assert!(p.position.apply_free(&[0.0; 2], 0.0, &mut out).is_err());
    assert!(JerkPrediction::new(0.0, 4).is_err());
    assert!(JerkPrediction::new(0.1, 0).is_err());
    assert!(JerkPrediction::new(f64::NAN, 4).is_err());
}
